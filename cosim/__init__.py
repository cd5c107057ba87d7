"""Co-simulation master, FMU builder and experiments for the tethered-satellite pointing testbed."""
