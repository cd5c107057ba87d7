"""Shared fixtures: the FMUs and the SSP are built once per test session into a temporary folder, with a private
cache; the venvs with only fmpy are made once per session too, and shared."""
import os
import signal
from pathlib import Path

import pytest

import cosim_build.builder as build
from fresh_venvs import FmpyVenvs


#: fixtures that make a fresh venv (pip installs: the ones with only fmpy, test_installed.py's of the wheel): every
#: test that uses one is slow, however it is marked
FRESH_VENV_FIXTURES = ("fmpy_venvs", "installed")


@pytest.hookimpl(tryfirst=True)  # before -m "not slow" deselects
def pytest_collection_modifyitems(items):
    for item in items:
        if any(name in item.fixturenames for name in FRESH_VENV_FIXTURES):
            item.add_marker(pytest.mark.slow)


@pytest.fixture(scope="session", autouse=True)
def default_interrupt_handler():
    """Python's own SIGINT handler for the session, as a terminal gives it: a suite started in the background by a
    shell without job control (``pytest &`` in a script) inherits SIGINT ignored, and so do the hosts it starts, where
    the interruption tests' Ctrl-C would then never arrive."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


@pytest.fixture(scope="session", autouse=True)
def private_cache(tmp_path_factory):
    """The session's own cache of checked FMUs and of the compiled loop (cosim.fmu_cache, cosim.compiled):
    the FMUs the tests build and break never reach the user's ~/.cache, and every session starts cold.

    pip's cache stays the user's (it holds downloads, not our builds): with it under the private folder every
    fresh venv of a session downloaded fmpy, cmake and lxml again, minutes of the suite's time."""
    user_cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    pip_cache = os.environ.get("PIP_CACHE_DIR") or user_cache / "pip"
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("XDG_CACHE_HOME", str(tmp_path_factory.mktemp("cache")))
        patch.setenv("PIP_CACHE_DIR", str(pip_cache))
        yield


@pytest.fixture(scope="session")
def fmpy_venvs(tmp_path_factory) -> FmpyVenvs:
    """The session's venvs with only fmpy, one per CPython (fresh_venvs.FmpyVenvs), each made when first asked for."""
    return FmpyVenvs(tmp_path_factory.mktemp("fmpy_venvs"))


@pytest.fixture(scope="session")
def fmpy_python(fmpy_venvs) -> Path:
    """The python of a fresh venv of the running CPython with only fmpy."""
    return fmpy_venvs.python()


@pytest.fixture(scope="session")
def fmpy_pythons(fmpy_venvs):
    """minor -> python of a fresh venv with only fmpy, for every CPython 3.9+ on this machine (the others reported)."""
    return fmpy_venvs.every_present()


@pytest.fixture(scope="session")
def built(tmp_path_factory):
    """(list of FMU paths, SSP path), freshly built from the sources."""
    return build.build_all(tmp_path_factory.mktemp("built"))


@pytest.fixture(scope="session")
def ssp_path(built) -> Path:
    return built[1]


@pytest.fixture(scope="session")
def fmu_paths(built):
    return {Path(p).stem: Path(p) for p in built[0]}


@pytest.fixture
def kept_checkpoints(monkeypatch):
    """Every checkpoint the runs of a test write, by tick: the bytes of each as saved, before the next replaces it."""
    from cosim import checkpoint

    kept = {}
    save = checkpoint.save

    def keep_every_checkpoint(path, taken):
        save(path, taken)
        kept[taken.tick] = Path(path).read_bytes()

    monkeypatch.setattr(checkpoint, "save", keep_every_checkpoint)
    return kept


@pytest.fixture
def here(tmp_path, monkeypatch):
    """The test's own working folder: the user's files live here, outputs go to ``out``."""
    monkeypatch.chdir(tmp_path)
    return tmp_path
