"""Fresh virtual environments with only fmpy, one per CPython, made once per test session and shared by its tests.

The suite's own process has this project installed, so an FMU that imported a name the checkout also provides
would look fine in it; the tests that need a host with nothing of ours run their scripts in these venvs, from an
empty folder, with an environment that names no Python path.
"""
import os
import shutil
import subprocess
import sys
import textwrap
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

#: the CPython minors 3.9+ the standalone tests run on, where this machine has them
MINORS = (9, 10, 11, 12, 13)


def _interpreter(minor):
    """A CPython 3.minor on this machine: the running one, pyenv's, or one on PATH."""
    if sys.version_info[:2] == (3, minor):
        return sys.executable
    pyenv = Path(os.environ.get("PYENV_ROOT", Path.home() / ".pyenv")) / "versions"
    for candidate in sorted(pyenv.glob(f"3.{minor}.*/bin/python3"), reverse=True):
        return str(candidate)
    return shutil.which(f"python3.{minor}")


def _clean_environment():
    return {key: value for key, value in os.environ.items() if not key.startswith(("PYTHON", "VIRTUAL_ENV"))}


def _make_venv(python, folder: Path):
    subprocess.run([python, "-m", "venv", str(folder)], check=True, capture_output=True)
    completed = subprocess.run([str(folder / "bin" / "python"), "-m", "pip", "install", "--quiet", "fmpy"],
                               capture_output=True, text=True, env=_clean_environment())
    if completed.returncode != 0:
        pytest.fail(f"pip install fmpy under {python} failed: {completed.stderr.strip().splitlines()[-1:]}")
    return folder / "bin" / "python"


def _run_script(python, script: str, *arguments, cwd: Path, timeout=600):
    path = cwd / "user_script.py"
    path.write_text(textwrap.dedent(script))
    completed = subprocess.run([str(python), str(path), *map(str, arguments)], cwd=cwd, capture_output=True,
                               text=True, env=_clean_environment(), timeout=timeout)
    assert completed.returncode == 0, completed.stderr[-3000:]
    return completed


class FmpyVenvs:
    """The session's venvs with only fmpy, by CPython minor, each made on its first request (several at once in
    parallel), then shared: the tests only run scripts in them, none installs anything into one."""

    def __init__(self, root: Path):
        self.root = root
        self._made = {}
        self._locks = {minor: threading.Lock() for minor in {*MINORS, sys.version_info.minor}}

    def python(self, minor=sys.version_info.minor) -> Path:
        """The python of the venv of CPython 3.minor (by default the running one)."""
        with self._locks[minor]:
            if minor not in self._made:
                self._made[minor] = _make_venv(_interpreter(minor), self.root / f"3.{minor}")
            return self._made[minor]

    def every_present(self):
        """minor -> python of the venv of every CPython of MINORS on this machine; the ones it lacks are reported."""
        present = [minor for minor in MINORS if _interpreter(minor)]
        with ThreadPoolExecutor(max_workers=len(present)) as pool:
            venvs = dict(zip(present, pool.map(self.python, present)))
        missing = [f"3.{minor}" for minor in MINORS if minor not in present]
        if missing:
            print(f"\nCPythons not on this machine, not tested: {', '.join(missing)}")
        return venvs
