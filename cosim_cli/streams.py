"""The command line's standard streams: a stdout that survives its reader going, a closed fd 1, undecodable arguments, one-line warnings."""
from __future__ import annotations

import os
import sys

from cosim.errors import CosimOSError
from . import PROG

__all__ = ["PipeSafe", "stdout_closed", "undecodable_argument", "warning_printer"]


class PipeSafe:
    """stdout that drops what it cannot write once its reader has gone (``tethered-pointing run | head -1``) or it failed.

    A failure other than a closed pipe (``> /dev/full``: ENOSPC) is kept in
    :attr:`error` for :func:`cosim_cli.main.main` to report in one line when the command ends.
    """

    def __init__(self, stream):
        self._stream = stream
        self.broken = False
        self.error = None

    def write(self, text):
        if not self.broken:
            try:
                return self._stream.write(text)
            except OSError as error:
                self._broke(error)
        return len(text)

    def flush(self):
        if not self.broken:
            try:
                self._stream.flush()
            except OSError as error:
                self._broke(error)

    def _broke(self, error: OSError):
        self.broken = True
        if not isinstance(error, BrokenPipeError):
            self.error = CosimOSError.of(error, "stdout")
        # the interpreter flushes stdout once more at exit: let that write go nowhere
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, self._stream.fileno())
        os.close(devnull)

    def __getattr__(self, name):
        return getattr(self._stream, name)


def stdout_closed() -> bool:
    """Whether fd 1 is closed (``tethered-pointing run >&-``); if so it is opened on /dev/null, so that no file the
    command opens becomes fd 1 and receives what an FMU prints."""
    try:
        os.fstat(1)
        return sys.stdout is None
    except OSError:
        devnull = os.open(os.devnull, os.O_WRONLY)
        if devnull != 1:
            os.dup2(devnull, 1)
            os.close(devnull)
        return True


def undecodable_argument(argv) -> str:
    """The first argument that is not valid UTF-8 (decoded with surrogate escapes), or ''."""
    for text in argv:
        if any("\udc80" <= character <= "\udcff" for character in text):
            return text
    return ""


def warning_printer():
    """A ``warnings.showwarning`` for one command: ``tethered-pointing: warning: ...`` on stderr, one line without
    the source line, each distinct message once (a campaign's runs and a run's components repeat theirs)."""
    shown = set()

    def show_warning(message, category, filename, lineno, file=None, line=None):
        text = str(message)
        if text not in shown:
            shown.add(text)
            print(f"{PROG}: warning: {text}", file=sys.stderr)

    return show_warning
