"""The package's version, in a module of its own so that the modules that record it (results,
exports) import it without importing the package they belong to."""

__all__ = ["__version__"]

__version__ = "0.1.0"
