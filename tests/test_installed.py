"""The package as a user installs it: a wheel in a fresh venv, run from an empty folder, nothing of the checkout."""
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from cosim_build.builder import FMU_SOURCES

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(python of a fresh venv with the wheel and pytest installed, an environment without the checkout)."""
    root = tmp_path_factory.mktemp("installed")
    # a copy of the sources, so that setuptools' build/ folder neither lands in the checkout nor brings stale files
    source = root / "source"
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(".git", ".venv", "build", "dist", "results", "*.egg-info",
                                                                 "__pycache__", ".pytest_cache", ".hypothesis", "*.fmu",
                                                                 "*.ssp", "_build", "_generated"))
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--wheel-dir", str(root / "dist"),
                    str(source)], check=True, capture_output=True, cwd=root)
    wheel = next((root / "dist").glob("tethered_pointing-*.whl"))
    subprocess.run([sys.executable, "-m", "venv", str(root / "venv")], check=True)
    python = root / "venv" / "bin" / "python"
    subprocess.run([str(python), "-m", "pip", "install", "--quiet", str(wheel), "pytest"], check=True,
                   capture_output=True)
    environment = {"PATH": f"{python.parent}:{os.environ['PATH']}", "HOME": str(root / "home"),
                   "XDG_CACHE_HOME": str(root / "cache"), "MPLBACKEND": "Agg"}
    (root / "home").mkdir()
    return python, environment, root


def _run(command, cwd, environment):
    return subprocess.run(command, cwd=cwd, env=environment, capture_output=True, text=True, timeout=600)


def test_the_wheel_carries_what_a_build_needs_and_runs_from_an_empty_folder(installed, tmp_path):
    python, environment, root = installed
    site = Path(_run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], tmp_path,
                     environment).stdout.strip())
    before = sorted(p.name for p in site.iterdir())
    empty = tmp_path / "empty"
    empty.mkdir()
    completed = _run(["tethered-pointing", "run", "--stop-time", "20"], empty, environment)
    assert completed.returncode == 0, completed.stderr
    assert (empty / "results" / "tethered_pointing-fine_pointing.csv").is_file()
    assert sorted(p.name for p in site.iterdir()) == before  # nothing built into site-packages
    cached = list((root / "cache" / "tethered-pointing").glob("*/ssp/tethered_pointing.ssp"))
    assert len(cached) == 1 and len(list(cached[0].parent.parent.glob("fmus/*.fmu"))) == len(FMU_SOURCES)
    assert (cached[0].parent / "kite_orbit.ssp").is_file()  # the second system, its nested parameter sets too
    # the cache is reused: the second run builds nothing
    stamp = cached[0].stat().st_mtime_ns
    assert _run(["tethered-pointing", "run", "--stop-time", "1", "--no-plot"], empty, environment).returncode == 0
    assert cached[0].stat().st_mtime_ns == stamp
    # tethered-pointing build --out writes where it is told, the same bytes as the cache
    assert _run(["tethered-pointing", "build", "--out", "mine"], empty, environment).returncode == 0
    assert (empty / "mine" / "ssp" / "tethered_pointing.ssp").read_bytes() == cached[0].read_bytes()
    assert "checkout" not in sysconfig.get_paths()["purelib"]


def test_the_benchmarks_campaign_ships_in_the_wheel(installed, tmp_path):
    # tethered-pointing bench read the checkout's examples/throughput.toml: site-packages/examples/... does not exist
    python, environment, _ = installed
    completed = _run([str(python), "-c", "from cosim_campaign.spec import load_campaign; "
                      "from cosim_tools.bench import THROUGHPUT_CAMPAIGN; print(load_campaign(THROUGHPUT_CAMPAIGN).name)"],
                     tmp_path, environment)
    assert completed.returncode == 0 and completed.stdout.strip() == "throughput", completed.stderr


def test_the_api_in_the_installed_package(installed, tmp_path):
    python, environment, _ = installed
    code = ("import cosim\n"
            "r = cosim.simulate(parameters={'vehicle.cm_offset': 1e-3, 'controller.estimate_cm': True},\n"
            "                   stop_time=5.0, outputs=['vehicle.attitude'], output_interval=0.5)\n"
            "assert r.data.dtype.names == ('time', 'vehicle.attitude') and len(r.data) == 11, r.data.dtype\n"
            "assert r.parameters['vehicle.cm_offset'] == 1e-3 and r.calculated_parameters['controller.K1'] > 0\n"
            "print(sorted(cosim.__all__))\n")
    completed = _run([str(python), "-c", code], tmp_path, environment)
    assert completed.returncode == 0, completed.stderr
    assert "simulate" in completed.stdout


def test_the_example_requirement_tests_run_as_a_users_suite_with_the_plugin(installed, tmp_path):
    python, environment, _ = installed
    suite = tmp_path / "suite"
    suite.mkdir()
    (suite / "test_requirements.py").write_bytes((ROOT / "examples" / "test_requirements.py").read_bytes())
    (suite / "test_failing.py").write_text(
        "from cosim_pytest import assert_bias_below\n\n"
        "def test_misalignment_without_the_estimator(cosim_run):\n"
        "    result = cosim_run(parameter_set='realistic_misalignment', stop_time=300.0)\n"
        "    assert_bias_below(result, 'controller.attitude_prior', 0.5, start=200.0, unit='arcsec')\n")
    completed = _run([str(python), "-m", "pytest", "-q", "-p", "no:cacheprovider"], suite, environment)
    assert "5 passed" in completed.stdout and "1 failed" in completed.stdout, completed.stdout[-3000:]
    assert "controller.attitude_prior mean over 200-300 s is -195.8 arcsec, required within ±0.5 arcsec" in \
        completed.stdout


def _first_contact_commands(code: str):
    """The commands of a shell block a newcomer types after the install: the install itself and the project's own
    suite (``python -m pytest`` naming no file, which is what runs this test) are left out."""
    for line in code.splitlines():
        kept = []
        for command in line.split("#")[0].split("&&"):
            command = command.strip()
            words = command.split()
            if not command or words[:2] == ["pip", "install"] or (
                    words[:3] == ["python", "-m", "pytest"] and not any(w.endswith(".py") for w in words)):
                continue
            kept.append(command)
        if kept:
            yield " && ".join(kept)


def test_every_command_of_the_readme_and_the_getting_started_page_works_after_pip_install(installed, tmp_path):
    import sys as _sys

    _sys.path.insert(0, str(ROOT / "tests"))
    from doc_blocks import blocks

    python, environment, _ = installed
    clone = tmp_path / "clone"  # what a fresh clone holds: the tracked files, nothing built
    tracked = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    for name in filter(None, tracked.decode().split("\0")):
        if (ROOT / name).is_file():
            (clone / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, clone / name)
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    page = (ROOT / "docs" / "getting-started.rst").read_text(encoding="utf-8")
    shell = [code for text in (readme, page) for language, code in blocks(text) if language == "bash"]
    commands = [command for code in shell for command in _first_contact_commands(code)]
    assert commands[0] == "tethered-pointing run" and len(commands) >= 15
    assert any(command.startswith("tethered-pointing run kite_orbit") for command in commands)
    for command in commands:
        completed = _run(["bash", "-e", "-c", command], clone, environment)
        assert completed.returncode == 0, (command, completed.stdout[-2000:], completed.stderr[-2000:])
        assert "Traceback" not in completed.stderr, (command, completed.stderr[-2000:])
    # the README's Python example, as a script
    (code,) = [code for language, code in blocks(readme) if language == "python" and "cosim.simulate" in code]
    completed = _run([str(python), "-c", code], clone, environment)
    assert completed.returncode == 0, completed.stderr[-2000:]
    assert (clone / "results" / "tethered_pointing-fine_pointing.csv").is_file()
    assert (clone / "results" / "kite" / "kite_orbit-inertial.csv").is_file()
    # `build --out out`: the docs' build folder, apart from the build/ that setuptools leaves after pip install .
    assert (clone / "out" / "ssp" / "tethered_pointing.ssp").is_file() and not (clone / "build" / "ssp").exists()
