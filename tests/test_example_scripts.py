"""The plain-fmpy example scripts' command lines: a usage line and status 2 before any FMU is loaded."""
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
CLOSED_LOOP = ROOT / "examples" / "fmpy_closed_loop.py"


def _closed_loop(*arguments):
    return subprocess.run([sys.executable, str(CLOSED_LOOP), *arguments], capture_output=True, text=True,
                          timeout=120)


@pytest.mark.parametrize("arguments", [(), ("a.ssp", "200", "extra")])
def test_the_closed_loop_example_without_its_ssp_prints_its_usage(arguments):
    completed = _closed_loop(*arguments)
    assert completed.returncode == 2
    assert completed.stderr.startswith("usage: python examples/fmpy_closed_loop.py SSP_FILE")
    assert "Traceback" not in completed.stderr


@pytest.mark.parametrize("stop", ["100", "50"])
def test_the_closed_loop_example_refuses_a_run_shorter_than_its_rms_window(stop):
    """The rms is taken after 100 s: a run that ends there has an empty window (numpy's nan and warning)."""
    completed = _closed_loop("no_such.ssp", stop)
    assert completed.returncode == 2
    assert f"STOP_TIME {stop} s is too short for the rms window, which starts at 100 s" in completed.stderr
    assert "nan" not in completed.stdout + completed.stderr and "Warning" not in completed.stderr


def test_the_closed_loop_example_refuses_a_stop_time_that_is_not_a_number():
    completed = _closed_loop("a.ssp", "long")
    assert completed.returncode == 2 and "STOP_TIME must be a number of seconds, not 'long'" in completed.stderr


@pytest.mark.parametrize("arguments", [(), ("no_such.fmu",), ("a.fmu", "b.fmu")])
def test_the_single_fmu_example_without_its_fmu_prints_its_usage(tmp_path, arguments):
    completed = subprocess.run([sys.executable, str(ROOT / "examples" / "fmpy_single_fmu.py"), *arguments],
                               capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert completed.returncode == 2 and "Traceback" not in completed.stderr
    assert completed.stderr.startswith("usage: python examples/fmpy_single_fmu.py [FMU_FILE")
    if len(arguments) < 2:
        assert "no such FMU: " + (arguments[0] if arguments else "out/fmus/AirBearingVehicle.fmu") in completed.stderr
