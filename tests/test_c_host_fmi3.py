"""The FMI 3.0 twins in C hosts without Python: misuse sequences, several FMUs in one process, state cycles,
the closed loop bit for bit as the FMI 2.0 twins.

As in tests/test_c_host.py, each binary is loaded with dlopen(RTLD_NOW | RTLD_LOCAL)
in an environment with no PYTHONHOME, PYTHONPATH or LD_LIBRARY_PATH.
"""
import subprocess
from pathlib import Path

import pytest
from fmpy import extract, read_model_description

import cosim_build.builder as build
from tests.test_c_host import (CLEAN_ENVIRONMENT, IDENTIFIERS, _outputs_in_c_host, compile_hosts, hosts,  # noqa: F401
                               run_scenarios, unzip_all, unzipped)
from tests.test_fmi3 import ORDER, STEP, Loop

KINDS = {"Float64": "F", "Int32": "I", "Boolean": "B", "Real": "F", "Integer": "I"}


@pytest.fixture(scope="session")
def hosts3(tmp_path_factory):
    return compile_hosts(tmp_path_factory.mktemp("c_hosts3"), ("fmi3_host", "fmi3_scenarios"), "fmu_runtime")


@pytest.fixture(scope="session")
def unzipped3(fmu_paths, tmp_path_factory):
    return unzip_all({name: build.fmi3_twin(path) for name, path in fmu_paths.items()},
                     tmp_path_factory.mktemp("unzipped3"))


def _spec(folder: Path, identifier: str) -> str:
    description = read_model_description(str(folder))
    variables = description.modelVariables
    first = {kind: next((v.valueReference for v in variables if test(v)), -1) for kind, test in {
        "input": lambda v: v.causality == "input" and v.type == "Float64",
        "parameter": lambda v: v.causality == "parameter" and v.variability == "fixed" and v.type == "Float64",
        "output": lambda v: v.causality == "output" and v.type == "Float64",
        "boolean": lambda v: v.type == "Boolean",
        "int32": lambda v: v.type == "Int32"}.items()}
    return (f"{folder}:{identifier}:{description.instantiationToken}:{first['input']}:{first['parameter']}:"
            f"{first['output']}:{first['boolean']}:{first['int32']}")


@pytest.mark.slow
@pytest.mark.parametrize("logging_on", [0, 1], ids=["loggingOn false", "loggingOn true"])
def test_misuse_state_cycles_and_all_fmi3_fmus_in_one_c_process(hosts3, unzipped3, logging_on):
    completed = run_scenarios(hosts3 / "fmi3_scenarios", logging_on,
                              [_spec(unzipped3[name], name) for name in IDENTIFIERS], checks_per_fmu=37)
    # every refusal reached the host's logger, with logging off too: 3 instantiations and 16 misuses per FMU
    assert completed.stderr.count(" 3] ") >= len(IDENTIFIERS) * 19
    assert "nValues is 2, but the 1 value references" in completed.stderr
    assert "fmi3EnterEventMode is not provided by this FMU" in completed.stderr


def _script(fmus, sets=(), connections=(), records=(), steps=200, stop_time=500.0, save_at=100) -> str:
    """fmi3_host's script: fmus [(folder, description)], the rest by index into fmus and value reference."""
    lines = [f"fmu {folder} {d.coSimulation.modelIdentifier} {d.instantiationToken}" for folder, d in fmus]
    lines += [f"set {i} {vr} {kind} {value!r}" for i, vr, kind, value in sets]
    lines += [f"connect {a} {x} {b} {y}" for a, x, b, y in connections]
    lines += [f"record {i} {vr} {kind}" for i, vr, kind in records]
    return "\n".join(lines + [f"run {steps} {STEP!r} {stop_time!r} {save_at}", ""])


def _run(hosts3, script) -> list:
    completed = subprocess.run([str(hosts3 / "fmi3_host")], input=script, capture_output=True, text=True,
                               env=CLEAN_ENVIRONMENT, timeout=600)
    assert completed.returncode == 0, completed.stderr[-2000:]
    return completed.stdout.splitlines()


@pytest.mark.parametrize("identifier", ["AirBearingVehicle", "PointingController", "OrbitalSubsatellite"])
def test_each_fmi3_twin_alone_in_a_c_host_gives_its_fmi2_twins_bits(hosts, unzipped, hosts3, unzipped3, identifier):
    """The FMI 2.0 C host's 200 steps of 0.05 s, every Real output: the same %.17g text, digit for digit."""
    two = _outputs_in_c_host(hosts, unzipped[identifier], identifier, CLEAN_ENVIRONMENT)
    assert two.returncode == 0, two.stderr
    description = read_model_description(str(unzipped3[identifier]))
    records = [(0, v.valueReference, "F") for v in description.modelVariables
               if v.causality == "output" and v.type == "Float64"]
    rows = _run(hosts3, _script([(unzipped3[identifier], description)], records=records, stop_time=10.0))
    assert rows[201] == "again" and rows[202:] == rows[101:201]  # restored at step 100: the same bits
    assert rows[1:201] == [row.split(" ", 1)[1] for row in two.stdout.splitlines()]  # less fmi2_host's time


class _Recorded(Loop):
    """The FMI 2.0 loop of tests/test_fmi3.py, keeping the parameter sets it makes before its first input."""

    def set(self, component, variable, value, kind="Real"):
        if not hasattr(self, "inputs"):
            self.__dict__.setdefault("parameters", []).append((component, variable, value, kind))
        super().set(component, variable, value, kind)


@pytest.mark.slow
def test_the_fmi3_closed_loop_in_a_c_host_is_the_fmi2_loops_bit_for_bit(ssp_path, hosts3, tmp_path):
    """The four laboratory FMI 3.0 FMUs, the SSD's parameters and connections, 500 s with every state saved
    and serialized at 250 s and the second half run again from it: every output at every communication
    point is the FMI 2.0 twins' (fmpy's FMU2Slave, the same Gauss-Seidel order)."""
    steps = int(round(500.0 / STEP))
    loop = _Recorded(ssp_path, tmp_path / "two", 2)
    expected = [loop.record()]
    for k in range(steps):
        loop.step(k)
        expected.append(loop.record())
    loop.close()
    index = {name: i for i, name in enumerate(ORDER)}
    fmus, references = [], {}
    for name in ORDER:
        twin = build.fmi3_twin(Path(ssp_path).parent.parent / "fmus" / f"{loop.fmus[name].modelIdentifier}.fmu")
        folder = Path(extract(str(twin), str(tmp_path / f"{name}3")))
        description = read_model_description(str(folder))
        fmus.append((folder, description))
        references[name] = {v.name: (v.valueReference, KINDS[v.type]) for v in description.modelVariables}
    sets = [(index[c], references[c][variable][0], KINDS[kind], float(value) if kind == "Real" else int(value))
            for c, variable, value, kind in loop.parameters]
    connections = [(index[a], references[a][x][0], index[b], references[b][y][0]) for a, x, b, y in loop.connections]
    records = [(index[name], *references[name][variable]) for name in ORDER for variable, _, _ in loop.outputs[name]]
    rows = _run(hosts3, _script(fmus, sets, connections, records, steps, 500.0, steps // 2))
    assert len(rows) == 1 + steps + 1 + steps // 2 and rows[steps + 1] == "again"
    assert rows[steps + 2:] == rows[steps // 2 + 1:steps + 1]  # restored at 250 s: the same bits
    got = [[float(text) for text in row.split()] for row in rows[:steps + 1]]
    assert got == expected
