"""Shared fixtures: the FMUs and the SSP are built once per test session into a temporary folder."""
import os
import shutil
import sys
from pathlib import Path

import pytest

from cosim import build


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


# pythonfmu's shared library keeps C++ statics and Python objects that are not safe to tear down
# during interpreter finalization: a process that loaded its FMUs has, rarely, aborted at exit
# ("corrupted double-linked list") after every test had passed. Once pytest has written its
# report and settled its exit status, leave without that teardown; the status is unchanged.
_EXIT_STATUS = {}


def pytest_sessionfinish(session, exitstatus):
    _EXIT_STATUS["status"] = int(exitstatus)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    if "status" in _EXIT_STATUS:
        from cosim.system import remove_extracted

        remove_extracted()
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_EXIT_STATUS["status"])
