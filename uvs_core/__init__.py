"""uvs: uncalibrated visual servoing with pluggable stages."""

from importlib import metadata

from .hookspecs import hookimpl

# The name pip knows this project by ("uvs" on PyPI is another project); the built-in plugins are
# the entry points this distribution declares.
DISTRIBUTION = "uvs-servo"

try:
    __version__ = metadata.version(DISTRIBUTION)
except metadata.PackageNotFoundError:  # imported from a source tree that was never installed
    __version__ = "0+unknown"

__all__ = ["DISTRIBUTION", "hookimpl", "__version__"]
