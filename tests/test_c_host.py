"""The FMUs in C hosts without Python: misuse sequences, several FMUs in one process, state cycles, finding Python.

The C host loads each FMU's binary with dlopen(RTLD_NOW | RTLD_LOCAL), as C and
C++ importers do, in an environment with no PYTHONHOME, PYTHONPATH or
LD_LIBRARY_PATH; the native layer must find a CPython shared library itself.
"""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from fmpy import extract, read_model_description

HOSTS = Path(__file__).with_name("c_host")
IDENTIFIERS = ("StepperTable", "AirBearingVehicle", "Autocollimator", "PointingController", "OrbitalSubsatellite")
CLEAN_ENVIRONMENT = {"PATH": "/usr/bin:/bin"}


def compile_hosts(folder: Path, names, headers: str) -> Path:
    """The C hosts ``names`` of tests/c_host built into ``folder``, against the checkout's folder ``headers``."""
    for name in names:
        subprocess.run(["gcc", "-O1", "-Wall", "-Werror", f"-I{HOSTS.parent.parent / headers}", "-o",
                        str(folder / name), str(HOSTS / f"{name}.c"), "-ldl", "-lm"], check=True)
    return folder


def unzip_all(paths: dict, root: Path) -> dict:
    """Each of the five FMUs of ``paths`` (identifier -> archive) unzipped into its folder below ``root``."""
    return {name: Path(extract(str(paths[name]), str(root / name))) for name in IDENTIFIERS}


@pytest.fixture(scope="session")
def hosts(tmp_path_factory):
    return compile_hosts(tmp_path_factory.mktemp("c_hosts"), ("fmi2_host", "fmi2_scenarios"), "cosim_tools")


@pytest.fixture(scope="session")
def unzipped(fmu_paths, tmp_path_factory):
    return unzip_all(fmu_paths, tmp_path_factory.mktemp("unzipped"))


def _spec(folder: Path, identifier: str) -> str:
    description = read_model_description(str(folder))
    variables = description.modelVariables
    first = {kind: next(v.valueReference for v in variables if test(v)) for kind, test in {
        "input": lambda v: v.causality == "input" and v.type == "Real",
        "parameter": lambda v: v.causality == "parameter" and v.variability == "fixed" and v.type == "Real",
        "output": lambda v: v.causality == "output" and v.type == "Real"}.items()}
    return (f"{folder}:{identifier}:{description.guid}:{first['input']}:{first['parameter']}:{first['output']}:"
            f"{int(_tells_state_time(folder))}")


def run_scenarios(host: Path, logging_on: int, specs, checks_per_fmu=None) -> subprocess.CompletedProcess:
    """The scenario host ``host`` run on the FMUs of ``specs`` with ``logging_on``, in the clean environment;
    it must exit 0, every check held (and, given ``checks_per_fmu``, that many printed for each FMU)."""
    completed = subprocess.run([str(host), str(logging_on), *specs], capture_output=True, text=True,
                               env=CLEAN_ENVIRONMENT, timeout=300)
    assert completed.returncode == 0, completed.stdout + completed.stderr[-2000:]
    if checks_per_fmu is not None:
        lines = completed.stdout.splitlines()
        assert lines[-1] == "0 checks failed" and len(lines) == 1 + len(specs) * checks_per_fmu, lines
    return completed


def _tells_state_time(folder: Path) -> bool:
    """Whether the FMU's slave tells the time its states' model holds (ModelSlave.state_time)."""
    package = (folder / "resources" / "python_package.txt").read_text().strip()
    return "def state_time(" in (folder / "resources" / package / "fmu_runtime" / "model_slave.py").read_text()


@pytest.mark.slow
@pytest.mark.parametrize("logging_on", [0, 1], ids=["loggingOn false", "loggingOn true"])
def test_misuse_state_cycles_and_all_fmus_in_one_c_process(hosts, unzipped, logging_on):
    completed = run_scenarios(hosts / "fmi2_scenarios", logging_on,
                              [_spec(unzipped[name], name) for name in IDENTIFIERS], checks_per_fmu=22)
    # every refusal reached the host's logger, with logging off too: 9 per FMU (wrong GUID and 8 misuses)
    assert completed.stderr.count(" 3] ") >= len(IDENTIFIERS) * 9


STATE_TIME = """

    def state_time(self, state):  # the test's stand-in until the slave has its own
        return None if state["model"] is None else state["model"]["time"]
"""


@pytest.mark.parametrize("logging_on", [0, 1], ids=["loggingOn false", "loggingOn true"])
def test_a_state_whose_header_time_is_not_its_models_is_refused_in_a_c_host(hosts, unzipped, tmp_path, logging_on):
    """On a copy of the vehicle whose slave tells its states' model time (its own state_time, or a stand-in)."""
    folder = tmp_path / "vehicle"
    shutil.copytree(unzipped["AirBearingVehicle"], folder)
    if not _tells_state_time(folder):
        package = (folder / "resources" / "python_package.txt").read_text().strip()
        model_slave = folder / "resources" / package / "fmu_runtime" / "model_slave.py"
        text = model_slave.read_text()
        marker = "    def get_fmu_state(self) -> dict:"
        assert text.count(marker) == 1
        model_slave.write_text(text.replace(marker, STATE_TIME.strip("\n") + "\n\n" + marker))
    assert _tells_state_time(folder)
    completed = run_scenarios(hosts / "fmi2_scenarios", logging_on, [_spec(folder, "AirBearingVehicle")])
    assert "AirBearingVehicle a state whose time is not its model's ok" in completed.stdout.splitlines()
    assert "is not its model's time 2" in completed.stderr


def _outputs_in_c_host(hosts, folder: Path, identifier: str, environment) -> subprocess.CompletedProcess:
    description = read_model_description(str(folder))
    references = [str(v.valueReference) for v in description.modelVariables if v.causality == "output"
                  and v.type == "Real"]
    return subprocess.run([str(hosts / "fmi2_host"), str(folder), identifier, description.guid, "200", "0.05",
                           *references], capture_output=True, text=True, env=environment, timeout=120)


def _pyenv_library(minor):
    root = Path(os.environ.get("PYENV_ROOT", Path.home() / ".pyenv")) / "versions"
    found = sorted(root.glob(f"3.{minor}.*/lib/libpython3.{minor}.so.1.0"), reverse=True)
    return found[0] if found else None


@pytest.mark.slow
@pytest.mark.parametrize("minor", [9, 10, 12, 13], ids=lambda m: f"3.{m}")
def test_a_c_host_runs_the_fmus_on_any_cpython_it_is_given_bit_for_bit(hosts, unzipped, minor):
    library = _pyenv_library(minor)
    if library is None:
        pytest.skip(f"no CPython 3.{minor} shared library on this machine")
    for identifier in ("AirBearingVehicle", "PointingController", "OrbitalSubsatellite"):
        default = _outputs_in_c_host(hosts, unzipped[identifier], identifier, CLEAN_ENVIRONMENT)
        chosen = _outputs_in_c_host(hosts, unzipped[identifier], identifier,
                                    dict(CLEAN_ENVIRONMENT, FMU_PYTHON_LIBRARY=str(library)))
        assert default.returncode == 0 and chosen.returncode == 0, chosen.stderr
        assert chosen.stdout == default.stdout and len(chosen.stdout.splitlines()) == 200


def test_another_python_first_on_path_does_not_matter(hosts, unzipped):
    other = next((p.parent for minor in (13, 12, 10, 9) if (p := _pyenv_library(minor))), None)
    if other is None:
        pytest.skip("no second CPython on this machine")
    path = f"{other.parent / 'bin'}:/usr/bin:/bin"
    default = _outputs_in_c_host(hosts, unzipped["Autocollimator"], "Autocollimator", CLEAN_ENVIRONMENT)
    shadowed = _outputs_in_c_host(hosts, unzipped["Autocollimator"], "Autocollimator", {"PATH": path})
    assert shadowed.returncode == 0, shadowed.stderr
    assert shadowed.stdout == default.stdout


def test_a_python_library_that_cannot_be_loaded_is_one_line_naming_it(hosts, unzipped):
    completed = _outputs_in_c_host(hosts, unzipped["StepperTable"], "StepperTable",
                                   dict(CLEAN_ENVIRONMENT, FMU_PYTHON_LIBRARY="/nowhere/libpython3.99.so"))
    assert completed.returncode != 0
    assert "FMU_PYTHON_LIBRARY=/nowhere/libpython3.99.so cannot be loaded" in completed.stderr


def test_the_python_host_is_used_as_it_is(fmu_paths):
    """In a Python host the FMU never loads a second interpreter: the process keeps one libpython."""
    code = ("import sys; from fmpy import simulate_fmu; simulate_fmu(sys.argv[1], stop_time=1.0); "
            "maps = open('/proc/self/maps').read(); "
            "print(len({line.split()[-1] for line in maps.splitlines() if 'libpython' in line}))")
    completed = subprocess.run([sys.executable, "-c", code, str(fmu_paths["StepperTable"])], capture_output=True,
                               text=True, check=True)
    assert completed.stdout.strip() in ("0", "1")  # 0 for a static interpreter
