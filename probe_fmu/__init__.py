"""A model that does nothing, behind eight inputs and eight outputs: what a crossing of the FMI boundary costs."""
