"""This process's temporary folder: extracted archives live in it, and it goes when the process ends.

Every temporary file of the master (an extracted ``.ssp``, extracted FMUs, a
campaign worker's copy of the ``.ssp``) lives in one folder per process,
``$TMPDIR/cosim_<pid>_<random>``.  It is removed when the process exits, also
a multiprocessing worker's (whose ``atexit`` handlers never run) and after an
interruption.  A process killed outright cannot remove it; the folder then
holds a lock file that no living process holds any more, and the next
process that makes its own folder removes it.

A file or folder made in a shared place and renamed into it when complete
(a cache entry, a compiled library, a built FMU) is made in a
:func:`partial_folder` there, which works the same way: locked while its
process lives, removed when it is done, and by the next process that makes
one in the same place after a kill.

A program this process runs to completion (the C compiler) runs through
:func:`run_owned`, so that it ends with the process, even a killed one, and
makes its temporary files in the process's folder.
"""
from __future__ import annotations

import fcntl
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from multiprocessing import util
from pathlib import Path
from typing import Dict, Iterator, Optional, Tuple

from .errors import CosimOSError

__all__ = ["PARTIAL", "PREFIX", "partial_folder", "process_folder", "release", "remove_process_folder", "remove_stale",
           "run_owned"]

#: Name prefix of every process folder, in the temporary directory.
PREFIX = "cosim_"
#: Name prefix of a partial folder, in the place its contents are renamed into.
PARTIAL = ".cosim-partial_"
_LOCK = ".lock"
_MAKING = f".{PREFIX}new_"  # a folder between its making and its lock: the sweep leaves it a minute
_MAKING_SECONDS = 60
_folders: Dict[str, Tuple[int, Path, object]] = {}  # temporary directory -> (pid, folder, open lock file)


def _lock(path: Path):
    stream = open(path, "a+b")
    try:
        fcntl.flock(stream.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        stream.close()
        return None
    return stream


def remove_stale(root: Optional[Path] = None, pattern: str = f"{PREFIX}*_*") -> None:
    """Remove the folders matching ``pattern`` in ``root`` (default: $TMPDIR) whose process was killed (their lock is free)."""
    root = Path(root or tempfile.gettempdir())
    for folder in root.glob(pattern):
        lock = folder / _LOCK
        try:
            held = _lock(lock) if lock.is_file() else None
        except OSError:  # another user's folder, or gone meanwhile
            continue
        if held is not None:
            shutil.rmtree(folder, ignore_errors=True)
            held.close()
    for folder in root.glob(f"{_MAKING}*"):  # killed between mkdtemp and its lock
        try:
            if time.time() - folder.stat().st_mtime > _MAKING_SECONDS and _lock_is_free(folder / _LOCK):
                shutil.rmtree(folder, ignore_errors=True)
        except OSError:
            continue


def _lock_is_free(path: Path) -> bool:
    if not path.exists():
        return True
    held = _lock(path)
    if held is None:
        return False
    held.close()
    return True


def _locked_folder(root: Path, name: str):
    """(a new folder ``root/name<random>``, its held lock): made under a name the sweep ignores, locked,
    then renamed, so a folder the sweep can see is always locked while its process lives."""
    making = Path(tempfile.mkdtemp(prefix=_MAKING, dir=root))
    stream = _lock(making / _LOCK)
    folder = root / f"{name}{making.name[len(_MAKING):]}"
    making.rename(folder)
    return folder, stream


def process_folder() -> Path:
    """This process's temporary folder, made (and stale ones removed) on first use.

    A forked child gets its own, and so does a change of :data:`tempfile.tempdir`.
    """
    root = tempfile.gettempdir()
    entry = _folders.get(root)
    if entry is not None and entry[0] == os.getpid() and entry[1].is_dir():
        return entry[1]
    try:
        remove_stale(Path(root))
        folder, stream = _locked_folder(Path(root), f"{PREFIX}{os.getpid()}_")
    except OSError as error:  # a full or unwritable temporary directory: say so, not "unreadable input"
        raise CosimOSError(error.errno, error.strerror, root, "$TMPDIR") from error
    _folders[root] = (os.getpid(), folder, stream)
    # multiprocessing runs its finalizers at exit in the main process and in its workers alike
    util.Finalize(None, remove_process_folder, args=(root,), exitpriority=1)
    return folder


@contextmanager
def partial_folder(parent) -> Iterator[Path]:
    """A new folder in ``parent`` to make something in and rename it into ``parent`` when complete.

    Removed when the block ends (what was renamed out of it stays); after a
    kill, by the next process that makes a partial folder in ``parent``. The
    folder itself may be renamed to become the finished thing: call
    :func:`release` on it first, so that it carries no lock.
    """
    parent = Path(parent)
    parent.mkdir(parents=True, exist_ok=True)
    remove_stale(parent, f"{PARTIAL}*")
    folder, stream = _locked_folder(parent, f"{PARTIAL}{os.getpid()}_")
    try:
        yield folder
    finally:
        shutil.rmtree(folder, ignore_errors=True)
        stream.close()


def release(folder: Path) -> None:
    """Take the lock file out of a :func:`partial_folder` that is about to be renamed into its final name."""
    (Path(folder) / _LOCK).unlink(missing_ok=True)


def remove_process_folder(root: Optional[str] = None) -> None:
    """Remove this process's folder in ``root`` (default: every one it made)."""
    for key in [root] if root is not None else list(_folders):
        entry = _folders.get(key)
        if entry is None or entry[0] != os.getpid():
            continue
        del _folders[key]
        shutil.rmtree(entry[1], ignore_errors=True)
        entry[2].close()


# The guard between this process and a program it runs: the program (gcc, and the cc1, as and ld it starts) in a
# process group of its own, which the guard kills when this process ends however it ends (its pidfd; a look
# every 0.05 s where the kernel has none), or when it is told to (SIGTERM).  A SIGKILLed build left gcc
# running for a second, writing into a folder nobody would read.
_GUARD = """
import os, select, signal, subprocess, sys, time
parent, command = int(sys.argv[1]), sys.argv[2:]
signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the parent, which tells the guard with SIGTERM
try:
    watched = os.pidfd_open(parent)
except ProcessLookupError:
    sys.exit(1)
except (AttributeError, OSError):
    watched = None
child = subprocess.Popen(command, start_new_session=True)
def end(*_):
    try:
        os.killpg(child.pid, signal.SIGKILL)
    except ProcessLookupError:  # ended already, with all it started
        pass
    os._exit(1)
signal.signal(signal.SIGTERM, end)
if watched is not None:  # woken by whichever ends first
    if watched in select.select([watched, os.pidfd_open(child.pid)], [], [])[0]:
        end()
else:
    while child.poll() is None:
        if os.getppid() != parent:
            end()
        time.sleep(0.05)
child.wait()
sys.exit(child.returncode)
"""


def run_owned(command, cwd=None) -> subprocess.CompletedProcess:
    """Run ``command`` to its end like ``subprocess.run(capture_output=True, text=True)``, but never beyond
    this process: it and every process it starts are killed when this process ends (a SIGKILL too) or an
    exception (an interruption) leaves the call.

    Its temporary files (gcc's ``cc*.s`` and ``cc*.o``) are made in this process's folder
    (:func:`process_folder`, as ``$TMPDIR``): a kill leaves them there, and the next process's sweep removes
    them with it, where in ``$TMPDIR`` itself nothing would."""
    environment = dict(os.environ, TMPDIR=str(process_folder()))
    guard = subprocess.Popen([sys.executable, "-I", "-S", "-c", _GUARD, str(os.getpid()), *command], cwd=cwd,
                             env=environment, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        stdout, stderr = guard.communicate()
    except BaseException:
        guard.send_signal(signal.SIGTERM)
        guard.wait()
        raise
    return subprocess.CompletedProcess(command, guard.returncode, stdout, stderr)
