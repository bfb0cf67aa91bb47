"""The package version, in one place (agplan.__version__ and the files that record it)."""
__version__ = "0.1.0"
