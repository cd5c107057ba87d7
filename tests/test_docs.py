"""The API reference builds with Sphinx, warnings as errors, and its variable tables come from the declarations."""
import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

import cosim_build.builder as build

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_the_sphinx_docs_build_without_a_warning_and_list_every_variable(tmp_path):
    pytest.importorskip("sphinx")
    completed = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
                                str(ROOT / "docs"), str(tmp_path / "html")], capture_output=True, text=True,
                               timeout=300)
    assert completed.returncode == 0, completed.stderr[-3000:]
    api = (tmp_path / "html" / "api.html").read_text(encoding="utf-8")
    for name in ("cosim.api.simulate", "cosim.api.build", "cosim.errors.FmuError",
                 "cosim_metrics.pointing.window_metrics", "cosim_pytest.requirements.assert_rms_below"):
        assert f'id="{name}"' in api, name
    variables = (tmp_path / "html" / "_generated" / "variables.html").read_text(encoding="utf-8")
    for source in build.FMU_SOURCES:
        for variable in build.slave_class(source).VARIABLES:
            assert f"<code class=\"docutils literal notranslate\"><span class=\"pre\">{variable.name}</span></code>" \
                in variables, variable.name


def _readme_references(text):
    """``(file, name)`` for every test tests/README.md names, its prefixes resolved as the text defines them.

    A legend (`` `X::` is `tests/test_x.py` ``) holds until it is defined again;
    ``file.py::name`` names its file; ``…::name`` is in the file named before it.
    A name ending in ``…`` is the beginning of one.
    """
    legend = re.compile(r"`([A-Z]{1,2})(?:::)?`\s+is\s+`(tests/test_\w+\.py)`")
    reference = re.compile(r"`(?:([A-Z]{1,2})::|((?:tests/)?test_\w+\.py)::|…::)(test_\w+…?)")
    events = sorted([(m.start(), "legend", m) for m in legend.finditer(text)]
                    + [(m.start(), "reference", m) for m in reference.finditer(text)], key=lambda e: e[0])
    prefixes, last, found = {}, None, []
    for _, kind, match in events:
        if kind == "legend":
            prefixes[match.group(1)] = match.group(2)
            continue
        prefix, named, name = match.groups()
        if prefix is not None:
            assert prefix in prefixes, f"tests/README.md: prefix {prefix}:: is not defined before {name}"
            last = prefixes[prefix]
        elif named is not None:
            last = named if named.startswith("tests/") else f"tests/{named}"
        assert last is not None, name
        found.append((last, name))
    return found


def _test_names(path):
    """The test functions pytest collects from ``path`` (at module level and in ``Test`` classes)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names = {node.name for node in tree.body if isinstance(node, ast.FunctionDef)}
    for node in tree.body:
        if isinstance(node, ast.ClassDef) and node.name.startswith("Test"):
            names |= {item.name for item in node.body if isinstance(item, ast.FunctionDef)}
    return {name for name in names if name.startswith("test")}


def test_every_test_the_tests_readme_names_exists():
    references = _readme_references((ROOT / "tests" / "README.md").read_text(encoding="utf-8"))
    assert len(references) > 100
    names = {}
    missing = []
    for path, name in references:
        if path not in names:
            names[path] = _test_names(ROOT / path) if (ROOT / path).is_file() else set()
        if not (any(n.startswith(name[:-1]) for n in names[path]) if name.endswith("…") else name in names[path]):
            missing.append(f"{path}::{name}")
    assert not missing, missing


def _module_table(readme):
    """The modules the first table of ``readme`` headed ``| module |`` or ``| file |`` lists (``x.py``)."""
    rows, inside = [], False
    for line in readme.read_text(encoding="utf-8").splitlines():
        if re.match(r"\|\s*(module|file)\s*\|", line):
            inside = True
        elif inside and line.startswith("|"):
            rows += re.findall(r"`(\w+\.py)`", line.split("|")[1])
        elif inside:
            break
    return rows


@pytest.mark.parametrize("package", ["plant_fmu", "controller_fmu"])
def test_a_model_packages_readme_lists_exactly_its_modules(package):
    listed = _module_table(ROOT / package / "README.md")
    modules = sorted(path.name for path in (ROOT / package).glob("*.py") if path.name != "__init__.py")
    assert len(listed) == len(set(listed)), listed
    assert sorted(listed) == modules, f"{package}/README.md's module table: {sorted(listed)}, the package: {modules}"
