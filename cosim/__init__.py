"""Co-simulation master of FMI 2.0 co-simulation FMUs and SSP 1.0 systems, on fmpy.

The public API is :func:`build`, :func:`simulate`, :class:`Result` and :class:`RunOptions`
(:mod:`cosim.api`, :mod:`cosim.options`); the modules below them are the master's internals.
"""

__version__ = "0.2.0"

from .api import Built, Result, RunOptions, build, simulate  # noqa: E402  (after __version__, which the builder reads)
from .errors import CosimError, CosimTypeError, FmuError  # noqa: E402

__all__ = ["Built", "CosimError", "CosimTypeError", "FmuError", "Result", "RunOptions", "__version__", "build",
           "simulate"]
