"""The ``hdmpjax`` subcommands ``train``, ``eval``, ``plot``, ``render``: each a ``main(argv)``."""
