"""rodsim: Monte-Carlo piles of two-dimensional rods and synthetic backlit photos of them.

Lengths are in rod diameters D unless a name says otherwise (``_px`` for pixels).
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("rodpiles")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"
