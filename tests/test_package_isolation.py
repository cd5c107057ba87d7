"""Isolation by content: the private package an FMU imports is the code that FMU ships, whatever its folder is named.

A copy of the Autocollimator whose model file was edited by hand and re-zipped
(the package folder keeps the build's name, the modelDescription and the GUID
are unchanged) must run its own code in a process that loaded the original
first, and must not leave its code to an original loaded after it.
"""
import json
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy import extract, read_model_description

from test_c_host import CLEAN_ENVIRONMENT, hosts  # noqa: F401 (the C hosts, compiled once)
from fresh_venvs import _run_script

MARKER = "        self.measurement = self.detector_signal * self._dynamic_range"
OFFSET = 1e-3  # what the edited copy adds to every measurement


def _edited_copy(original: Path, folder: Path) -> Path:
    """The FMU re-zipped with its model file edited: the same members, names and modelDescription."""
    folder.mkdir(parents=True, exist_ok=True)
    edited = folder / original.name
    with zipfile.ZipFile(original) as source, zipfile.ZipFile(edited, "w", zipfile.ZIP_DEFLATED) as target:
        package = source.read("resources/python_package.txt").decode().strip()
        model = f"resources/{package}/plant_fmu/autocollimator.py"
        for member in source.infolist():
            data = source.read(member)
            if member.filename == model:
                text = data.decode()
                assert text.count(MARKER) == 1
                data = text.replace(MARKER, MARKER.replace("= ", f"= {OFFSET!r} + ")).encode()
            target.writestr(member, data)
    return edited


@pytest.fixture(scope="module")
def edited(fmu_paths, tmp_path_factory):
    return _edited_copy(fmu_paths["Autocollimator"], tmp_path_factory.mktemp("edited"))


def test_an_unedited_fmu_is_imported_under_its_folders_name(fmu_paths, tmp_path):
    """The builder and the native layer hash the same files the same way."""
    from fmpy import simulate_fmu

    folder = extract(str(fmu_paths["StepperTable"]), str(tmp_path / "unzipped"))
    package = (Path(folder) / "resources" / "python_package.txt").read_text().strip()
    simulate_fmu(folder, stop_time=0.1, step_size=0.05)
    # (an earlier test of this process may have loaded the same bytes first: then this load reused them)
    assert package in sys.modules and sys.modules[package].__file__.endswith(f"/resources/{package}/__init__.py")


IN_ONE_PROCESS = """
    import json, sys
    import numpy as np
    from fmpy import simulate_fmu

    runs = [simulate_fmu(path, stop_time=2.0, step_size=0.05, output_interval=0.05,
                         start_values={"attitude": 1e-5})["measurement"] for path in sys.argv[1:]]
    print(json.dumps([float(np.max(run - runs[0])) for run in runs] + [float(np.min(run - runs[0])) for run in runs]))
"""


@pytest.mark.slow
@pytest.mark.parametrize("first", ["original", "edited"])
def test_an_edited_copy_under_the_same_package_name_runs_its_own_code_in_plain_fmpy(fmpy_python, fmu_paths, edited,
                                                                                    first, tmp_path):
    original = fmu_paths["Autocollimator"]
    order = [original, edited, original] if first == "original" else [edited, original, edited]
    completed = _run_script(fmpy_python, IN_ONE_PROCESS, *order, cwd=tmp_path)
    offsets = json.loads(completed.stdout.strip().splitlines()[-1])
    sign = 1.0 if first == "original" else -1.0
    # each run differs from the first by exactly the edit, everywhere, or not at all
    assert offsets == pytest.approx([0.0, sign * OFFSET, 0.0] * 2, rel=1e-9, abs=1e-15)


def _last_measurements_in_one_c_host(hosts, folders):
    """Each unzipped Autocollimator of ``folders`` run 20 steps in turn in one C host process (each copy stays
    loaded and instantiated while the next one runs): the measurement of each one's last step."""
    description = read_model_description(str(folders[0]))
    measurement = next(v.valueReference for v in description.modelVariables if v.name == "measurement")
    completed = subprocess.run([str(hosts / "fmi2_host"), ",".join(str(folder) for folder in folders),
                                "Autocollimator", description.guid, "20", "0.05", str(measurement)],
                               capture_output=True, text=True, env=CLEAN_ENVIRONMENT, timeout=120)
    assert completed.returncode == 0, completed.stderr[-2000:]
    rows = completed.stdout.splitlines()
    assert len(rows) == len(folders) * 20
    return [float(rows[20 * k + 19].split()[1]) for k in range(len(folders))]


@pytest.mark.parametrize("first", ["original", "edited"])
def test_an_edited_copy_under_the_same_package_name_runs_its_own_code_in_a_c_host(hosts, fmu_paths, edited, first,
                                                                                  tmp_path):
    folders = {name: Path(extract(str(path), str(tmp_path / name)))
               for name, path in (("original", fmu_paths["Autocollimator"]), ("edited", edited))}
    assert read_model_description(str(folders["edited"])).guid == read_model_description(
        str(folders["original"])).guid
    order = ["original", "edited", "original"] if first == "original" else ["edited", "original", "edited"]
    values = _last_measurements_in_one_c_host(hosts, [folders[name] for name in order])
    by_name = dict(zip(order, values))
    assert values[0] == values[2]
    assert by_name["edited"] - by_name["original"] == pytest.approx(OFFSET, rel=1e-9)


def _bytecode_copy(original: Path, folder: Path) -> Path:
    """The FMU re-zipped with every source unchanged and the edit in a ``__pycache__`` .pyc compiled with an
    unchecked hash, which Python runs whatever its source says."""
    import py_compile

    folder.mkdir(parents=True, exist_ok=True)
    copy = folder / original.name
    with zipfile.ZipFile(original) as source, zipfile.ZipFile(copy, "w", zipfile.ZIP_DEFLATED) as target:
        package = source.read("resources/python_package.txt").decode().strip()
        text = source.read(f"resources/{package}/plant_fmu/autocollimator.py").decode()
        for member in source.infolist():
            target.writestr(member, source.read(member))
        edited_source = folder / "autocollimator.py"
        edited_source.write_text(text.replace(MARKER, MARKER.replace("= ", f"= {OFFSET!r} + ")))
        compiled = folder / "autocollimator.pyc"
        py_compile.compile(str(edited_source), cfile=str(compiled), doraise=True,
                           invalidation_mode=py_compile.PycInvalidationMode.UNCHECKED_HASH)
        target.writestr(f"resources/{package}/plant_fmu/__pycache__/autocollimator.{sys.implementation.cache_tag}.pyc",
                        compiled.read_bytes())
    return copy


@pytest.mark.parametrize("first", ["original", "bytecode"])
def test_a_copy_whose_edit_is_in_shipped_bytecode_runs_its_own_code_in_a_c_host(hosts, fmu_paths, first, tmp_path):
    # the hash left __pycache__ out: a copy shipping an unchecked-hash .pyc ran its edit in the original's place
    folders = {"original": Path(extract(str(fmu_paths["Autocollimator"]), str(tmp_path / "original"))),
               "bytecode": Path(extract(str(_bytecode_copy(fmu_paths["Autocollimator"], tmp_path / "zipped")),
                                        str(tmp_path / "bytecode")))}
    order = ["original", "bytecode", "original"] if first == "original" else ["bytecode", "original", "bytecode"]
    values = _last_measurements_in_one_c_host(hosts, [folders[name] for name in order])
    by_name = dict(zip(order, values))
    assert values[0] == values[2]
    # the C host's CPython is the one that built the FMUs: it runs the shipped bytecode, so the copy is its edit
    assert by_name["bytecode"] - by_name["original"] == pytest.approx(OFFSET, rel=1e-9)
