"""The package version, in one place (read by ``granfrag/__init__.py``, run.json and ``--version``)."""
__version__ = "0.1.0"
