"""Pure-Python physics models of the tethered-satellite pointing testbed (vehicle, stepper table, autocollimator)."""
