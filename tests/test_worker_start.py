"""A campaign stopped while its fork server starts a worker leaves no traceback on the terminal (issue 22).

The fork server forks a worker, then the campaign's process writes it the pickled process object; a
`tethered-pointing reproduce` interrupted in between printed, after its one ``interrupted`` line, the
fork server's traceback of the new worker's ``UnpicklingError: pickle data was truncated``.  Here the
campaign's side of that start is played by hand (the pipe cut after half the pickle, or before any of
it) against the fork server the campaign backend makes (:func:`cosim_campaign.backends.worker_context`):
the worker ends with nothing printed, while a worker that fails for another reason still says why.
"""
import subprocess
import sys
import textwrap

import pytest

_START = textwrap.dedent("""
    import os, pickle, sys
    from multiprocessing import forkserver
    from cosim_campaign.backends import worker_context

    worker_context()  # the campaign's fork server, with its preloaded modules
    status, data = forkserver.connect_to_new_process([])
    forkserver.read_signed(status)  # the worker's pid: it is forked and reads its process object
    sent = {"truncated": pickle.dumps({"name": "x" * 1000})[:500], "absent": b"", "not a process": pickle.dumps(42)}
    os.write(data, sent[sys.argv[1]])
    os.close(data)
    print(forkserver.read_signed(status))  # its exit status
""")


@pytest.mark.parametrize("sent", ["truncated", "absent"])
def test_a_worker_whose_campaign_stopped_sending_ends_without_a_traceback(sent):
    completed = subprocess.run([sys.executable, "-c", _START, sent], capture_output=True, text=True, timeout=120)
    assert completed.stdout.strip() == "1", completed.stderr  # it ended, with nothing to run
    assert completed.stderr == ""


def test_a_worker_that_fails_otherwise_still_prints_why():
    completed = subprocess.run([sys.executable, "-c", _START, "not a process"], capture_output=True, text=True,
                               timeout=120)
    assert completed.stdout.strip() == "1"
    assert "Traceback" in completed.stderr
