"""rodvision: photos of two-dimensional rod piles into rod tables, and rod tables into measures.

Lengths are in rod diameters D unless a name says otherwise (``_px`` for pixels).
"""

from rodsim import __version__  # one version for the distribution

__all__ = ["__version__"]
