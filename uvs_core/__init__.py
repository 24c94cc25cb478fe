"""uvs: uncalibrated visual servoing with pluggable stages."""

from .hookspecs import hookimpl

__version__ = "0.1.0"

__all__ = ["hookimpl", "__version__"]
