"""The arrows between the layers point one way (ARCHITECTURE.md): checked on every import of every module."""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
OURS = {"fmu_runtime", "plant_fmu", "controller_fmu", "probe_fmu", "cosim", "cosim_build", "cosim_metrics",
        "cosim_campaign", "cosim_experiments", "cosim_tools", "cosim_cli", "cosim_pytest"}
#: What each layer may import of ours, besides itself.
ALLOWED = {
    "fmu_runtime": set(),
    "plant_fmu": {"fmu_runtime"},
    "controller_fmu": {"fmu_runtime"},
    "probe_fmu": {"fmu_runtime"},
    "cosim": set(),
    "cosim_build": {"fmu_runtime", "plant_fmu", "controller_fmu", "probe_fmu", "cosim"},
    "cosim_metrics": {"fmu_runtime"},
    "cosim_campaign": {"cosim", "cosim_metrics"},
    "cosim_experiments": {"cosim", "cosim_metrics", "cosim_campaign", "cosim_build", "plant_fmu", "controller_fmu",
                          "fmu_runtime"},
    "cosim_tools": {"cosim", "cosim_metrics", "cosim_campaign", "cosim_experiments", "cosim_build", "probe_fmu",
                    "fmu_runtime"},
    "cosim_pytest": {"cosim", "fmu_runtime"},
    "cosim_cli": OURS - {"cosim_cli", "cosim_pytest"},
}
#: The public API builds the default system when asked to: the one arrow from the master to the builder.
FILE_ALLOWED = {"cosim/api.py": {"cosim_build"}}
#: The builder may read the master's version and GUID convention, and nothing else of it.
NARROW = {("cosim_build", "cosim"): {"cosim", "cosim.content_guid", "cosim.scratch"}}


def imports(path: Path):
    """Every module an import statement of ``path`` names, at any depth, resolved against the package."""
    package = path.relative_to(ROOT).parts[0]
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                yield package  # a relative import stays inside its package
            else:
                yield node.module


MODULES = sorted(p for package in ALLOWED for p in (ROOT / package).rglob("*.py"))


@pytest.mark.parametrize("path", MODULES, ids=[str(p.relative_to(ROOT)) for p in MODULES])
def test_a_module_imports_only_the_layers_below_it(path):
    package = path.relative_to(ROOT).parts[0]
    for name in imports(path):
        top = name.split(".")[0]
        if top not in OURS or top == package:
            continue
        allowed = ALLOWED[package] | FILE_ALLOWED.get(path.relative_to(ROOT).as_posix(), set())
        assert top in allowed, f"{path.relative_to(ROOT)} imports {name}: {package} may not import {top}"
        narrow = NARROW.get((package, top))
        assert narrow is None or name in narrow, f"{path.relative_to(ROOT)} imports {name}; only {sorted(narrow)}"


def test_every_package_is_in_the_map_and_the_map_covers_the_checkout():
    packages = {p.parent.name for p in ROOT.glob("*/__init__.py")}
    assert packages == OURS


def test_the_master_knows_nothing_about_tethers():
    words = ("tether", "vehicle", "attitude", "arcsec", "controller")
    for path in (ROOT / "cosim").glob("*.py"):
        code = "\n".join(line for line in path.read_text(encoding="utf-8").splitlines()
                         if not line.lstrip().startswith("#"))
        tree = ast.parse(code)
        names = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)} | {
            n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)}
        assert not [w for w in words if any(w in name.lower() for name in names)], path.name
