"""railcorr — rail corrugation growth simulator.

The tool of Vila Tortosa et al. (2014): a cyclic track, a flexible rotating wheelset in
Eulerian coordinates, a non-Hertzian non-steady contact model (Rust kernel, ``railcorr._core``)
and Archard wear, coupled in a feedback loop. SI units inside the code throughout.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("railcorr")
except PackageNotFoundError:  # pragma: no cover - running from a source tree without install
    __version__ = "0+unknown"

__all__ = ["__version__"]
