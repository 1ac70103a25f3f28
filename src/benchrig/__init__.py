"""benchrig: test-bench orchestration and data logging for a five-bar robotic leg."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("benchrig")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
