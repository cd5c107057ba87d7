"""FMUs once checked and extracted, kept by content in a folder that later processes share.

:func:`cosim.fmu_loader.load_fmu` checks an FMU the first time its bytes are seen
on a machine and adds it here: extracted into a folder named by the SHA-256
of the archive, in ``$XDG_CACHE_HOME/tethered-pointing/master/fmus``
(``~/.cache/...``), with the bytecode of its private Python package compiled
once (its ``__pycache__``: importing it from source is most of what
instantiating an FMU first costs) and a marker written last that holds its
unpacked size.  A later process (another run, a campaign or ``cosim
reproduce`` worker) only reads its modelDescription.  A folder appears
complete or not at all (extracted beside it in a :func:`cosim.scratch.partial_folder`,
then renamed; one left by a killed process is removed by the next that adds one); folders no
process has used for 30 days are removed when a new one is added.  Where the
cache cannot be written, ``load_fmu`` extracts into the process's temporary
folder as before (:mod:`cosim.scratch`).
"""
from __future__ import annotations

import compileall
import os
import shutil
import time
from pathlib import Path
from typing import Optional, Tuple

from .scratch import partial_folder, release
from .archive import extract_archive

__all__ = ["add", "cache_root", "cached"]

#: written last into a cached folder: the FMU's unpacked size; its modification time is the folder's last use
MARKER = ".checked"
UNUSED_DAYS = 30


def cache_root() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "tethered-pointing" / "master" / "fmus"


def cached(digest: str) -> Optional[Tuple[Path, int]]:
    """(folder, unpacked size) of the FMU with this SHA-256 when an earlier process checked and added it."""
    folder = cache_root() / digest[:32]
    try:
        unpacked = int((folder / MARKER).read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return None
    try:
        os.utime(folder / MARKER)
    except OSError:
        pass
    return folder, unpacked


def _prune(root: Path) -> None:
    limit = time.time() - UNUSED_DAYS * 86400
    for folder in root.iterdir():
        try:
            if (folder / MARKER).stat().st_mtime < limit:
                shutil.rmtree(folder, ignore_errors=True)
        except OSError:  # a folder being added (no marker yet) or removed by another process
            continue


def add(fmu_path: Path, digest: str, unpacked: int, allowance: int) -> Optional[Path]:
    """Extract the checked FMU ``fmu_path`` into the cache; its folder, or None when the cache cannot be written."""
    folder = cache_root() / digest[:32]
    try:
        with partial_folder(folder.parent) as partial:
            extract_archive(fmu_path, partial, allowance)
            # compiled now, whatever PYTHONDONTWRITEBYTECODE says: every later process imports it
            compileall.compile_dir(str(partial / "resources"), quiet=2)
            (partial / MARKER).write_text(f"{unpacked}\n{fmu_path.name}\n")
            release(partial)
            try:
                partial.rename(folder)
            except OSError:  # another process added it first (theirs is the same content), or a broken one is there
                if cached(digest) is None:
                    shutil.rmtree(folder, ignore_errors=True)
                    partial.rename(folder)
        _prune(folder.parent)
        return folder
    except OSError:
        return None
