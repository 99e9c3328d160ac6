"""The package version, a foundation every layer may read (the package's ``__init__`` re-exports it)."""

__version__ = "0.1.0"
