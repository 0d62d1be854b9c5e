"""The ``hdmpjax`` subcommands ``train``, ``eval``, ``plot`` and ``render``: each a ``main(argv)``."""
