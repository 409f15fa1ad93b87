"""The package version, in one place: pyproject.toml reads it (``dynamic``), and so do
``granfrag/__init__.py``, run.json and ``granfrag --version``."""
__version__ = "0.1.0"
