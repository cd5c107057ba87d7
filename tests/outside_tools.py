"""Where the suite finds the outside FMI/SSP hosts built from source (fmusim, fmuCheck, OMSimulator), or why it skips.

The hosts are not on PyPI; the scripts in the project's ``../shared/tools`` (or any build of the same
versions) put them in one folder: ``$TETHERED_POINTING_TOOLS``, else ``~/.cache/tethered-pointing/tools``:

=============  =======================================  ==========================================
tool           path below the folder                    built by
=============  =======================================  ==========================================
fmusim         ``fmusim/fmusim``                        ``build_fmusim.sh REFERENCE_FMUS_GIT fmusim``
fmuCheck       ``fmucheck/fmuCheck.linux64``            ``build_fmucheck.sh FCC_GIT FMIL_GIT fmucheck``
OMSimulator    ``omsimulator/bin/OMSimulator``          ``build_omsimulator.sh OMS_GIT OMS_3RD omsimulator``
=============  =======================================  ==========================================

A test asks :func:`outside_tool` and is skipped, naming the path it looked for, where the tool is not built.
"""
import os
from pathlib import Path

import pytest

__all__ = ["TOOLS_DIR", "TOOL_PATHS", "outside_tool"]

#: read once at import, before conftest's private cache moves XDG_CACHE_HOME for the session
TOOLS_DIR = Path(os.environ.get("TETHERED_POINTING_TOOLS") or Path.home() / ".cache" / "tethered-pointing" / "tools")

TOOL_PATHS = {
    "fmusim": Path("fmusim") / "fmusim",
    "fmuCheck": Path("fmucheck") / "fmuCheck.linux64",
    "OMSimulator": Path("omsimulator") / "bin" / "OMSimulator",
}


def outside_tool(name: str) -> Path:
    """The path of an outside host's executable, or skip the calling test saying where it was looked for."""
    path = TOOLS_DIR / TOOL_PATHS[name]
    if not (path.is_file() and os.access(path, os.X_OK)):
        pytest.skip(f"{name} is not built at {path} (build it with the script named in tests/outside_tools.py, "
                    f"or set TETHERED_POINTING_TOOLS)")
    return path
