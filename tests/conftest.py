"""Shared fixtures: the FMUs and the SSP are built once per test session into a temporary folder, with a private cache."""
from pathlib import Path

import pytest

import cosim_build.builder as build


@pytest.fixture(scope="session", autouse=True)
def private_cache(tmp_path_factory):
    """The session's own cache of checked FMUs and of the compiled loop (cosim.fmu_cache, cosim.compiled):
    the FMUs the tests build and break never reach the user's ~/.cache, and every session starts cold."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("XDG_CACHE_HOME", str(tmp_path_factory.mktemp("cache")))
        yield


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
