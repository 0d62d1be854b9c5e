"""The UR3 scene's MJCF files, installed as the package ``hdmpjax.mjcf`` (``pyproject.toml``'s
``package-dir``) so that ``importlib.resources`` finds them in any install."""
