"""Imported by the campaign's fork server only: a worker whose campaign stopped while starting it ends in silence.

The fork server forks a worker, then the campaign's process writes it the pickled process object.
A campaign interrupted or killed in between leaves the new worker reading a truncated pickle, and
the fork server prints what it raises (``UnpicklingError: pickle data was truncated``, ``EOFError``)
as a traceback on the user's terminal, after the campaign's own ``interrupted`` line.  The worker
has nothing to run and nobody to tell: that error is not printed.  Any other error still is (a
worker that cannot start explains why, as the campaign's refusal says).
"""
import pickle
import sys

__all__ = ["excepthook"]

_printed = sys.excepthook


def excepthook(kind, value, traceback) -> None:
    """``sys.excepthook``, silent for a start whose campaign stopped sending (a truncated or absent pickle)."""
    if issubclass(kind, (EOFError, pickle.UnpicklingError)):
        return
    _printed(kind, value, traceback)


sys.excepthook = excepthook
