"""cosim.scratch: no temporary folder is left after a success, a failure or an interruption; a killed run's is swept."""
import os
import signal
import subprocess
import sys
import tempfile

import pytest

import cosim_campaign as campaign
from cosim import scratch
from cosim.recorder import partial_path

from cli_checks import CAMPAIGN, _child, _run, _wait_for


SEQUENCE = """
import sys
from cosim_cli.main import main
ssp, toml = sys.argv[1:3]
statuses = [main(["run", ssp, "--stop-time", "2", "--no-plot", "--out", "ok"]),
            main(["run", ssp, "--stop-time", "2", "--no-plot", "--out", "failed", "--set", "vehicle.max_step=1e-5"]),
            main(["campaign", toml, "--no-progress", "--workers", "2"])]
sys.exit(0 if statuses == [0, 2, 1] else 1)
"""


@pytest.mark.slow
def test_no_temporary_folder_is_left_after_success_failure_interruption_or_a_kill(ssp_path, here, monkeypatch):
    folders = {name: here / name for name in ("sequence", "campaign", "ctrl-c", "killed")}
    for folder in folders.values():
        (folder / "tmp").mkdir(parents=True)
    # two runs of the same point: one fine, one with a design that fails during its run
    text = CAMPAIGN.format(ssp=ssp_path.as_posix()).replace("stop_time = 2.0", "stop_time = 40.0").replace(
        '["noise_rms_0_2"]', '["noise_rms_0_40"]') + ("[parameters]\n'controller.sample_period' = 0.1\n"
                                                      "[grid]\n'controller.time_constant' = [0.2, 8.0]\n")
    (folders["sequence"] / "c.toml").write_text(text)
    (folders["campaign"] / "c.toml").write_text(text.replace("runs = 1", "runs = 20"))
    env = lambda folder: dict(os.environ, TMPDIR=str(folder / "tmp"))  # noqa: E731
    sequence = subprocess.Popen([sys.executable, "-c", SEQUENCE, str(ssp_path), "c.toml"], cwd=folders["sequence"],
                                env=env(folders["sequence"]), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    interrupted = _child(ssp_path, folders["campaign"], "campaign", "c.toml", "--no-progress", "--workers", "2",
                         tmpdir=folders["campaign"] / "tmp")
    ctrl_c = subprocess.Popen([sys.executable, "-m", "cosim_cli", *_run(ssp_path, "--stop-time", "20000")],
                              cwd=folders["ctrl-c"], env=env(folders["ctrl-c"]), stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, start_new_session=True)
    killed = _child(ssp_path, folders["killed"], *_run(ssp_path, "--stop-time", "20000"),
                    tmpdir=folders["killed"] / "tmp")
    for process, folder in ((ctrl_c, folders["ctrl-c"]), (killed, folders["killed"])):
        _wait_for(lambda: partial_path(folder / "out" / "tethered_pointing-fine_pointing.csv").exists(), process, timeout=120)
    os.killpg(ctrl_c.pid, signal.SIGINT)  # Ctrl-C in a terminal: the whole process group
    killed.kill()
    journal = folders["campaign"] / "out" / campaign.JOURNAL
    _wait_for(lambda: journal.exists() and journal.stat().st_size > 0, interrupted, timeout=120)
    interrupted.send_signal(signal.SIGTERM)  # to the campaign's process alone: it stops its workers
    assert interrupted.wait(timeout=60) == 143 and interrupted.stderr.read() == b"tethered-pointing: interrupted\n"
    assert ctrl_c.wait(timeout=60) == 130 and ctrl_c.stderr.read() == b"tethered-pointing: interrupted\n"
    assert sequence.wait(timeout=300) == 0, sequence.stderr.read().decode()
    killed.wait()
    for name in ("sequence", "campaign", "ctrl-c"):
        assert not list((folders[name] / "tmp").iterdir()), name
    assert campaign.read_journal(journal)  # the runs that finished are kept, whole
    # a killed run cannot clean up: its folder, whose lock died with it, goes when the next process starts
    left = list((folders["killed"] / "tmp").iterdir())
    assert [p.name.startswith(scratch.PREFIX) for p in left] == [True]
    monkeypatch.setattr(tempfile, "tempdir", str(folders["killed"] / "tmp"))
    mine = scratch.process_folder()
    assert list((folders["killed"] / "tmp").iterdir()) == [mine]
    scratch.remove_process_folder(str(folders["killed"] / "tmp"))
    assert not list((folders["killed"] / "tmp").iterdir())


@pytest.mark.slow
def test_a_campaign_runs_its_workers_under_a_temporary_folder_too_long_for_their_socket(ssp_path, here):
    # the fork server's socket lives in multiprocessing's temporary folder and must fit the 108 bytes of an
    # AF_UNIX address; under a long $TMPDIR Python 3.11 and earlier put it there anyway and every worker died as
    # it started (found by running the suite under pytest-xdist, whose temporary paths are longer)
    deep = here / ("t" * 60) / ("m" * 60)
    deep.mkdir(parents=True)
    (here / "c.toml").write_text(CAMPAIGN.format(ssp=ssp_path.as_posix()).replace("runs = 1", "runs = 2"))
    done = subprocess.run([sys.executable, "-m", "cosim_cli", "campaign", "c.toml", "--no-progress", "--workers", "2"],
                          cwd=here, env=dict(os.environ, TMPDIR=str(deep)), capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    assert len(campaign.read_journal(here / "out" / campaign.JOURNAL)) == 2
    assert not list(deep.iterdir())  # this process's folder went at exit, and nothing of multiprocessing's is in it
