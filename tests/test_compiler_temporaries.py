"""The C compiler's temporary files live in the process's own folder, so a killed build leaves none behind (issue 22).

gcc writes ``cc*.s`` and ``cc*.o`` into ``$TMPDIR``; a build SIGKILLed while it compiled left them there, where
no sweep looks.  :func:`cosim.scratch.run_owned` now runs the compiler with ``$TMPDIR`` set to the process's
folder, which the next cosim process removes with everything in it.
"""
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from cosim import scratch
from test_killed_processes import _compilers, _marked_processes


def test_a_program_run_owned_has_the_process_folder_as_its_temporary_directory():
    completed = scratch.run_owned(["sh", "-c", 'printf %s "$TMPDIR"'])
    assert completed.returncode == 0
    assert completed.stdout == str(scratch.process_folder())


def _compiler_files(folder: Path) -> list:
    """The compiler's temporaries under ``folder``, read again when the build removes a folder while it is read."""
    while True:
        try:
            return list(folder.rglob("cc*.*"))
        except FileNotFoundError:
            continue


@pytest.mark.slow
def test_a_build_sigkilled_while_compiling_leaves_no_compiler_file_after_the_next_process(ssp_path, tmp_path):
    temporary = Path(tempfile.mkdtemp(prefix="k", dir="/tmp"))
    try:
        mark = f"COSIM_LEFTOVER_TEST={os.getpid()}_temporaries"
        environment = dict(os.environ, TMPDIR=str(temporary), COSIM_LEFTOVER_TEST=mark.split("=", 1)[1],
                           XDG_CACHE_HOME=str(tmp_path / "cache"))
        child = subprocess.Popen([sys.executable, "-m", "cosim_cli", "build", "--out", str(tmp_path / "out")],
                                 env=environment, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 120
        # killed once the compiler has written a temporary file (its assembler's input)
        while not _compiler_files(temporary) and child.poll() is None and time.monotonic() < deadline:
            time.sleep(0.005)
        made = _compiler_files(temporary)
        child.send_signal(signal.SIGKILL)
        child.wait()
        assert made, "the build never wrote a compiler temporary"
        assert all(path.parent.name.startswith(scratch.PREFIX) for path in made), made  # in the process's folder
        deadline = time.monotonic() + 5
        while (_marked_processes(mark) or _compilers(mark)) and time.monotonic() < deadline:
            time.sleep(0.01)
        subprocess.run([sys.executable, "-m", "cosim_cli", "info", str(ssp_path)], env=environment, check=True,
                       stdout=subprocess.DEVNULL)
        assert list(temporary.iterdir()) == []
    finally:
        shutil.rmtree(temporary, ignore_errors=True)
