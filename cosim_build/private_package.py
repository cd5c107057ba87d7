"""An FMU's Python code as one private package, under a name no other FMU or host package can take.

Every FMU ships its model package, :mod:`fmu_runtime` and pythonfmu's Python
files.  Shipped as top-level packages they would collide in a process that
loads two FMUs (the first one imported wins) or in a host that has its own
``pythonfmu``.  So the builder puts them all under one package named from the
model identifier and a hash of the code, ``_<identifier>_<hash>``, which the
native layer imports by file location, and turns the absolute imports between
them into relative ones: ``from plant_fmu import stepper`` in
``plant_fmu/fmus/stepper_table.py`` ships as ``from ...plant_fmu import stepper``.
The native layer computes the same hash from the files it finds at load and
imports the package under that name: two builds with different code, or a copy
edited after the build, therefore never share modules, and a second load of the
same bytes reuses the first.
"""
from __future__ import annotations

import ast
import hashlib
import re
from pathlib import Path
from typing import Dict, Iterable, Tuple

import pythonfmu

import fmu_runtime

__all__ = ["PACKAGE_FILE", "package_members", "relative_imports"]

#: resources/python_package.txt names the private package for the native layer.
PACKAGE_FILE = "resources/python_package.txt"
_SKIPPED = {"__main__.py"}  # pythonfmu's command line: not part of a slave's run time


class ImportStyleError(ValueError):
    """Shipped code imports a shipped package in a way that cannot be made relative."""


def _python_files(folder: Path, suffixes=(".py",)) -> Iterable[Tuple[str, bytes]]:
    for path in sorted(folder.rglob("*")):
        relative = path.relative_to(folder.parent)
        if (path.is_file() and path.suffix in suffixes and "__pycache__" not in relative.parts
                and "tests" not in relative.parts and path.name not in _SKIPPED):
            yield relative.as_posix(), path.read_bytes()


def relative_imports(source: bytes, module_path: str, shipped: Iterable[str]) -> bytes:
    """``source`` of the file ``module_path`` (e.g. ``plant_fmu/fmus/x.py``) with its imports of
    the ``shipped`` top-level packages made relative to the private package's root."""
    shipped = set(shipped)
    tree = ast.parse(source, module_path)
    # the package of a/b/c.py and of a/b/__init__.py is a.b, two below the root: '...' reaches it
    dots = "." * module_path.count("/") + "."
    lines = source.decode("utf-8").split("\n")
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] in shipped:
                    raise ImportStyleError(f"{module_path}:{node.lineno}: 'import {alias.name}' cannot ship in an "
                                           f"FMU; write 'from {alias.name.rsplit('.', 1)[0]} import ...'")
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module.split(".")[0] in shipped:
            line = lines[node.lineno - 1]
            rewritten, count = re.subn(rf"^(\s*from\s+)({re.escape(node.module)})\b", rf"\g<1>{dots}\g<2>", line)
            if count != 1:
                raise ImportStyleError(f"{module_path}:{node.lineno}: the import of {node.module} must start its line")
            lines[node.lineno - 1] = rewritten
    result = "\n".join(lines).encode("utf-8")
    ast.parse(result, module_path)
    return result


def package_members(identifier: str, script: str, model_package: str) -> Dict[str, bytes]:
    """The archive members of an FMU's private package, by archive name.

    ``script`` is the FMU class's dotted module (``plant_fmu.fmus.stepper_table``);
    ``model_package`` the top-level package of the models it uses.
    """
    model_folder = Path(__import__(model_package).__file__).parent
    folders = {
        model_package: (model_folder, (".py", ".md")),
        "fmu_runtime": (Path(fmu_runtime.__file__).parent, (".py",)),
        "pythonfmu": (Path(pythonfmu.__file__).parent, (".py",)),
    }
    code = {}
    for folder, suffixes in folders.values():
        for name, data in _python_files(folder, suffixes):
            code[name] = relative_imports(data, name, folders) if name.endswith(".py") else data
    code["__init__.py"] = (
        f'"""The Python code of the FMU {identifier}, loaded by its native layer from the FMU\'s own resources.\n\n'
        f'A private package (the name carries a hash of the code): nothing here is found through sys.path.\n"""\n'
        f"from .fmu_runtime.instantiation import factory\n\n"
        f"create = factory(__name__, {script!r}, {identifier!r})\n").encode()
    # every file of the package, as the native layer hashes them again at load (fmi2_python.c's BOOTSTRAP)
    digest = hashlib.sha256()
    for name in sorted(code):
        digest.update(name.encode() + b"\0" + hashlib.sha256(code[name]).digest())
    package = f"_{identifier}_{digest.hexdigest()[:12]}"
    members = {f"resources/{package}/{name}": data for name, data in code.items()}
    members[PACKAGE_FILE] = package.encode() + b"\n"
    return members
