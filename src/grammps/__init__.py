"""grammps: plan and run missions for teams of mobile robots in unknown, changing terrain."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("grammps")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0"

__all__ = ["__version__"]
