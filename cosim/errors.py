"""The master's exceptions: one base type, the FMU failure that carries its call as data, and interruption."""
from __future__ import annotations

import signal
from typing import Dict, Optional

__all__ = ["CosimError", "CosimTypeError", "CosimWarning", "FmuError", "Interrupted", "quoted"]


def quoted(name) -> str:
    """A name as every message shows it: quoted, with newlines and other unprintable characters escaped.

    ``repr`` of the text, so a name with a newline, a quote or a comma stays one
    unambiguous token and the message one line: ``quoted("a.b") == "'a.b'"``.
    """
    return repr(str(name))


class CosimError(Exception):
    """A user's mistake or an FMU failure, with a one-line message.

    The message names the file, element or variable and what is wrong; the
    command line prints it without a traceback.
    """


class CosimTypeError(CosimError, TypeError):
    """An argument of the API of a type it does not take (``parameters`` as a list, ``outputs`` as one str)."""


class FmuError(CosimError, RuntimeError):
    """An FMU's call returned an error status, or the FMU could not be instantiated.

    Attributes
    ----------
    component : str
        The component's name in the system.
    function : str
        The FMI function, e.g. ``fmi2DoStep``, or what the master was doing (``setting mass = -1.0``).
    time : float or None
        The component's time when the call failed [s]; None before initialization.
    status : str
        The FMI status the call returned (``error``, ``fatal``...), or ``exception``.
    model_message : str
        The FMU's own last error message, if it logged one.
    """

    def __init__(self, message: str, component: str, function: str, time: Optional[float], status: str,
                 model_message: str = ""):
        super().__init__(message)
        self.component, self.function, self.time, self.status = component, function, time, status
        self.model_message = model_message

    def __reduce__(self):  # raised in worker processes, so it must survive pickling with its fields
        return (type(self), (str(self), self.component, self.function, self.time, self.status, self.model_message))

    def fields(self) -> Dict[str, object]:
        """The failure as data, for journals and tables."""
        return {"component": self.component, "function": self.function, "time": self.time, "status": self.status,
                "model_message": self.model_message}


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM stopped a run; a ``KeyboardInterrupt``, so ``except Exception`` never swallows it.

    Attributes
    ----------
    signal : int
        The signal that arrived (``signal.SIGINT`` for Ctrl-C).
    """

    def __init__(self, signal_number: int = signal.SIGINT):
        super().__init__(signal_number)
        self.signal = signal_number

    @property
    def exit_status(self) -> int:
        """The shell's status for a process ended by this signal: 130 for SIGINT, 143 for SIGTERM."""
        return 128 + self.signal


class CosimWarning(UserWarning):
    """Something the master runs as told but that is probably not what the user meant (an open loop)."""
