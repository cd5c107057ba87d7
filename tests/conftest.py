"""Shared fixtures: the FMUs and the SSP are built once per test session into a temporary folder."""
import shutil
from pathlib import Path

import pytest

import cosim_build.builder as build


@pytest.fixture(scope="session")
def built(tmp_path_factory):
    """(list of FMU paths, SSP path), freshly built from the sources."""
    root = tmp_path_factory.mktemp("built")
    ssp_dir = root / "ssp"
    shutil.copytree(build.SSP_DIR, ssp_dir, ignore=shutil.ignore_patterns("*.ssp"))
    return build.build_all(root / "fmus", ssp_dir)


@pytest.fixture(scope="session")
def ssp_path(built) -> Path:
    return built[1]


@pytest.fixture(scope="session")
def fmu_paths(built):
    return {Path(p).stem: Path(p) for p in built[0]}
