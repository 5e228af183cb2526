"""The package's version (pyproject.toml's ``version``): ``hexapod_pin.__version__`` and the results' metadata."""

__version__ = "0.1.0"
