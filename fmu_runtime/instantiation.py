"""fmi2Instantiate's Python half: the GUID check and the slave object, for the FMU's private package."""
from __future__ import annotations

import importlib
import os

__all__ = ["GUID_FILE", "factory"]

#: The FMU's GUID, written by the builder beside the private package (resources/guid.txt).
GUID_FILE = "guid.txt"


def factory(package: str, script: str, class_name: str):
    """The ``create(instance_name, resources, guid)`` function of an FMU's private package.

    ``script`` is the FMU class's module relative to the package, e.g.
    ``plant_fmu.fmus.stepper_table``; it is imported at the first instantiation.
    """

    def create(instance_name: str, resources: str, guid: str):
        try:
            with open(os.path.join(resources, GUID_FILE), encoding="ascii") as file:
                own = file.read().strip()
        except (OSError, UnicodeDecodeError) as error:
            raise ValueError(f"cannot read the FMU's GUID from its resources ({error})") from None
        if guid != own:
            raise ValueError(f"the GUID {guid} is not this FMU's {own}: the host read another modelDescription")
        cls = getattr(importlib.import_module(f"{package}.{script}"), class_name)
        return cls(instance_name=instance_name, resources=resources)

    return create
