"""Nothing a killed process made survives the next cosim process (issue 22, item 5): temporary and partial folders."""
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import pytest

from cosim import fmu_cache, scratch

_MAKE_AND_WAIT = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    from cosim import scratch
    kind, parent = sys.argv[1], Path(sys.argv[2])
    if kind == "partial":
        held = scratch.partial_folder(parent)  # entered and never left: the process dies inside it
        (held.__enter__() / "half.bin").write_bytes(b"x" * 1000)
    else:
        import tempfile
        tempfile.tempdir = str(parent)
        (scratch.process_folder() / "extracted").mkdir()
    print("ready", flush=True)
    time.sleep(60)
""")


def _killed_while_holding(kind, parent):
    child = subprocess.Popen([sys.executable, "-c", _MAKE_AND_WAIT, kind, str(parent)], stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "ready"
        made = set(parent.iterdir())
        assert made, "the child made nothing"
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait()
    return made


@pytest.mark.slow
def test_a_partial_folder_of_a_killed_process_is_removed_by_the_next_one_made_there(tmp_path):
    left = _killed_while_holding("partial", tmp_path)
    assert {p.name.startswith(scratch.PARTIAL) for p in left} == {True}
    with scratch.partial_folder(tmp_path) as mine:
        assert set(tmp_path.iterdir()) == {mine}
    assert list(tmp_path.iterdir()) == []


def test_a_living_process_keeps_its_partial_folder(tmp_path):
    with scratch.partial_folder(tmp_path) as first:
        with scratch.partial_folder(tmp_path) as second:  # the sweep of the second spares the held first
            assert first.is_dir() and second.is_dir() and first != second


def test_the_temporary_folder_of_a_killed_process_is_removed_by_the_next_process(tmp_path, monkeypatch):
    left = _killed_while_holding("process", tmp_path)
    assert len(left) == 1 and next(iter(left)).name.startswith(scratch.PREFIX)
    scratch.remove_stale(tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_a_folder_killed_between_its_making_and_its_lock_goes_after_a_minute(tmp_path):
    stale = tmp_path / ".cosim_new_abc"
    stale.mkdir()
    scratch.remove_stale(tmp_path)
    assert stale.is_dir()  # perhaps a process that is about to lock it
    old = time.time() - 120
    os.utime(stale, (old, old))
    scratch.remove_stale(tmp_path)
    assert not stale.exists()


@pytest.mark.slow
def test_a_cache_entry_half_extracted_by_a_killed_process_is_removed_and_redone(tmp_path, monkeypatch, fmu_paths):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    root = fmu_cache.cache_root()
    root.mkdir(parents=True)
    _killed_while_holding("partial", root)
    fmu = fmu_paths["Autocollimator"]
    digest = "f" * 64
    folder = fmu_cache.add(fmu, digest, 1, 1 << 30)
    assert folder is not None and fmu_cache.cached(digest) == (folder, 1)
    assert sorted(p.name for p in root.iterdir()) == [folder.name]
    assert not (folder / ".lock").exists()


def _marked_processes(mark):
    """Pids of the processes whose environment carries ``mark``: a campaign's process and all it started."""
    found = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/environ", "rb") as stream:
                    if mark.encode() in stream.read():
                        found.append(int(entry))
            except OSError:
                continue
    return found


#: how long the processes a killed campaign started may take to end: a worker ends at once (its pidfd
#: wakes it), the fork server when it next looks at its pipe, which it does only after importing its
#: preloaded modules (a second or two on a busy machine), the resource tracker when both have gone
ENDED_WITHIN = 5.0


@pytest.mark.parametrize("when, delay", [("starting", 0.3), ("first runs", 0.0), ("in full flow", 0.7),
                                         ("later", 2.0)])
@pytest.mark.slow
def test_a_campaign_sigkilled_leaves_no_worker_fork_server_or_tracker_running(ssp_path, tmp_path, when, delay):
    mark = f"COSIM_LEFTOVER_TEST={os.getpid()}_{when.replace(' ', '_')}"
    campaign_file = tmp_path / "c.toml"
    campaign_file.write_text(f'[campaign]\nname = "k"\nssp = "{ssp_path}"\nstop_time = 200.0\nruns = 40\nseed = 1\n'
                             'seeds = ["sensor.seed"]\nmetrics = ["qbar_rms_20_200"]\noutput = "out"\n')
    environment = dict(os.environ, COSIM_LEFTOVER_TEST=mark.split("=", 1)[1])
    child = subprocess.Popen([sys.executable, "-m", "cosim_cli", "campaign", str(campaign_file), "--workers", "2"],
                             cwd=tmp_path, env=environment, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    if when != "starting":  # the campaign, its tracker, its fork server and a worker at least
        deadline = time.monotonic() + 60
        while len(_marked_processes(mark)) < 4 and time.monotonic() < deadline and child.poll() is None:
            time.sleep(0.05)
    time.sleep(delay)
    started = _marked_processes(mark)
    child.send_signal(signal.SIGKILL)
    child.wait()
    deadline = time.monotonic() + ENDED_WITHIN
    while _marked_processes(mark) and time.monotonic() < deadline:
        time.sleep(0.05)
    left = _marked_processes(mark)
    for pid in left:  # not to leave them to the rest of the suite
        os.kill(pid, signal.SIGKILL)
    assert when == "starting" or len(started) >= 4, f"no worker had started: {child.stderr.read()}"
    assert not left, [open(f"/proc/{pid}/cmdline", "rb").read()[:120] for pid in left if os.path.exists(f"/proc/{pid}")]


@pytest.mark.slow
@pytest.mark.parametrize("command", ["campaign", "reproduce"])
def test_a_sigkilled_campaign_or_reproduce_leaves_no_multiprocessing_folder_and_no_tracker_warning(ssp_path, tmp_path,
                                                                                                    command):
    # multiprocessing's pymp-* folder (the fork server's socket) stayed in $TMPDIR after a kill, and the resource
    # tracker, unlinking the semaphores the killed parent held, warned of "leaked semaphore objects" on its stderr
    # a $TMPDIR as short as /tmp's children: the fork server's socket path must fit 108 bytes
    temporary = Path(tempfile.mkdtemp(prefix="k", dir="/tmp"))
    try:
        _killed_campaign_leaves_nothing(ssp_path, tmp_path, command, temporary)
    finally:
        shutil.rmtree(temporary, ignore_errors=True)


def _killed_campaign_leaves_nothing(ssp_path, tmp_path, command, temporary):
    mark = f"COSIM_LEFTOVER_TEST={os.getpid()}_{command}"
    (tmp_path / "c.toml").write_text(f'[campaign]\nname = "k"\nssp = "{ssp_path}"\nstop_time = 200.0\nruns = 40\n'
                                     'seed = 1\nseeds = ["sensor.seed"]\nmetrics = ["qbar_rms_20_200"]\noutput = "out"\n')
    arguments = (["campaign", "c.toml", "--workers", "2"] if command == "campaign" else
                 ["reproduce", str(ssp_path), "--out", "report", "--jobs", "2"])
    environment = dict(os.environ, TMPDIR=str(temporary), COSIM_LEFTOVER_TEST=mark.split("=", 1)[1])
    child = subprocess.Popen([sys.executable, "-m", "cosim_cli", *arguments], cwd=tmp_path, env=environment,
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 60
    while len(_marked_processes(mark)) < 4 and time.monotonic() < deadline and child.poll() is None:
        time.sleep(0.05)
    assert child.poll() is None, child.stderr.read()
    time.sleep(0.5)
    child.send_signal(signal.SIGKILL)
    child.wait()
    deadline = time.monotonic() + ENDED_WITHIN
    while _marked_processes(mark) and time.monotonic() < deadline:
        time.sleep(0.05)
    for pid in _marked_processes(mark):
        os.kill(pid, signal.SIGKILL)
    stderr = child.stderr.read().decode()  # every process that held the pipe has ended
    assert "leaked semaphore" not in stderr, stderr[-2000:]
    assert [p.name for p in temporary.iterdir() if p.name.startswith("pymp-")] == []
    # the killed process's own folder, which now holds multiprocessing's, goes with the next cosim process
    subprocess.run([sys.executable, "-m", "cosim_cli", "info", str(ssp_path)], env=environment, check=True,
                   stdout=subprocess.DEVNULL)
    assert list(temporary.iterdir()) == []


def _compilers(mark):
    """The marked processes that are the C compiler or one of the programs it runs (cc1, as, collect2, ld)."""
    found = []
    for pid in _marked_processes(mark):
        try:
            with open(f"/proc/{pid}/comm") as stream:
                name = stream.read().strip()
        except OSError:
            continue
        if name in ("gcc", "cc1", "as", "collect2", "ld"):
            found.append((pid, name))
    return found


@pytest.mark.slow
def test_a_sigkilled_build_leaves_no_compiler_running(tmp_path):
    # gcc ran on for about a second after its build was SIGKILLed, writing into a folder no one would read
    mark = f"COSIM_LEFTOVER_TEST={os.getpid()}_build"
    environment = dict(os.environ, COSIM_LEFTOVER_TEST=mark.split("=", 1)[1], XDG_CACHE_HOME=str(tmp_path / "cache"))
    child = subprocess.Popen([sys.executable, "-m", "cosim_cli", "build", "--out", str(tmp_path / "out")],
                             env=environment, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while not _compilers(mark) and child.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    assert _compilers(mark), "the build never ran the compiler"
    child.send_signal(signal.SIGKILL)
    child.wait()
    deadline = time.monotonic() + 0.5  # gcc took about a second more before
    while _marked_processes(mark) and time.monotonic() < deadline:
        time.sleep(0.01)
    left = _marked_processes(mark)
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    assert not left, [open(f"/proc/{pid}/cmdline", "rb").read()[:120] for pid in left if os.path.exists(f"/proc/{pid}")]
