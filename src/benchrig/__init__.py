"""benchrig: test-bench orchestration and data logging for a five-bar robotic leg."""

#: The package version (``pyproject.toml`` reads it from here: one place, no metadata lookup,
#: which would cost ~60 ms at every start of the command line).
__version__ = "0.1.0"

__all__ = ["__version__"]
