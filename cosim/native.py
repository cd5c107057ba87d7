"""The FMUs' linux64 entry library (``fmu_loader.c``), compiled reproducibly at build time.

Every FMU ships two Linux libraries: ``binaries/linux64/<modelIdentifier>.so``,
compiled here from :file:`fmu_loader.c`, and pythonfmu's own
``libpythonfmu-export.so`` next to it.  The first makes the Python library
global in the host process and forwards the FMI calls to the second, so a C or
C++ host that has no Python loaded can run the FMU with no ``LD_PRELOAD``.

The library is compiled rather than committed: a few lines of C, built with
fixed flags in a folder of fixed name, so the same sources, compiler and
interpreter give the same bytes (the linker's build id is a hash of the
content).  It records which Python library it loads, that of the interpreter
running the build: an importing machine needs that CPython, see
:func:`python_requirement`.
"""
from __future__ import annotations

import functools
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

from .errors import CosimError

SOURCE = Path(__file__).with_name("fmu_loader.c")
REAL_LIBRARY = "libpythonfmu-export.so"  # pythonfmu's binary, shipped next to the entry library
COMPILER = "gcc"
# no debug information, no paths, no timestamps: the output depends on the source and flags only
FLAGS = ("-std=gnu11", "-O2", "-g0", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall", "-Werror",
         "-Wl,--build-id=sha1", "-Wl,--hash-style=gnu")


def libpython() -> tuple:
    """(soname, absolute path) of the Python library the FMUs open in a host without Python.

    The interpreter running the build gives both when it was built with
    ``--enable-shared``.  A static interpreter (python-build-standalone, some
    conda builds) has no library to point at: the FMUs then still run in every
    host that already has a Python (fmpy, libcosimpy), and a C host needs the
    distribution's ``libpython3.X.so.1.0`` on its loader path.
    """
    soname = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY")
    folder = sysconfig.get_config_var("LIBDIR")
    if soname and soname.startswith("libpython") and ".so" in soname and folder:
        path = Path(folder) / soname
        if path.is_file():
            return soname, str(path)
    standard = f"libpython{sys.version_info.major}.{sys.version_info.minor}.so.1.0"
    return standard, standard


def python_requirement() -> str:
    """What an importing machine needs, in one line (for the README and error messages)."""
    soname, path = libpython()
    return (f"CPython {sys.version_info.major}.{sys.version_info.minor} as the shared library {soname}, "
            f"on the dynamic loader's search path or at {path}")


@functools.lru_cache(maxsize=None)
def _compile(source: bytes, soname: str, path: str) -> bytes:
    compiler = shutil.which(COMPILER)
    if compiler is None:
        raise CosimError(f"{SOURCE.name}: building the FMUs' linux64 binary needs a C compiler "
                         f"('{COMPILER}' is not on PATH; on Debian/Ubuntu: apt-get install gcc)")
    with tempfile.TemporaryDirectory(prefix="cosim_native_") as folder:
        # fixed file names, compiled from inside the folder: no temporary path reaches the output
        Path(folder, "fmu_loader.c").write_bytes(source)
        defines = [f'-DLIBPYTHON_SONAME="{soname}"', f'-DLIBPYTHON_PATH="{path}"',
                   f'-DREAL_LIBRARY="{REAL_LIBRARY}"']
        command = [compiler, *FLAGS, *defines, "fmu_loader.c", "-o", "fmu_loader.so", "-ldl", "-lpthread"]
        completed = subprocess.run(command, cwd=folder, capture_output=True, text=True)
        if completed.returncode != 0:
            message = (completed.stderr.strip().splitlines() or ["no message"])[0]
            raise CosimError(f"{SOURCE.name}: {COMPILER} failed ({message})")
        return Path(folder, "fmu_loader.so").read_bytes()


def entry_library() -> bytes:
    """The compiled linux64 entry library (compiled once per process)."""
    return _compile(SOURCE.read_bytes(), *libpython())
