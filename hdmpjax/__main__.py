"""``python -m hdmpjax`` is the ``hdmpjax`` command."""

from hdmpjax.cli import main

main()
