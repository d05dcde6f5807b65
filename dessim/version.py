"""The installed version of dessim (``0.0.0+unknown`` in a checkout that is not installed)."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("dessim")
except PackageNotFoundError:
    __version__ = "0.0.0+unknown"
