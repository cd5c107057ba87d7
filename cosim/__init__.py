"""Co-simulation master of FMI 2.0 co-simulation FMUs and SSP 1.0 systems, on fmpy."""

__version__ = "0.2.0"
