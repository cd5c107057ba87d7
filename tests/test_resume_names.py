"""A resumed run writes under the name of the run its checkpoint was taken from, never over another name's results.

The command line names a run's files after the ``.ssp`` it is given (``SYSTEM-SET.csv``); a copy of the SSP
under another name has the same SHA-256, so a resume of the first run's checkpoint with the copy passed every
check and wrote its results under the copy's name, over whatever that name's run had left (issue 22).  Now the
checkpoint records the name of its results file, and a resume on the command line that would write another is
refused in one line naming both, before anything is written; the API writes where its caller says.
"""
import shutil

from cosim import checkpoint
from cosim.simulation import simulate
from cosim_cli import main as cli


def test_a_resume_with_a_copy_of_the_ssp_under_another_name_is_refused_naming_both(ssp_path, tmp_path, capsys):
    copy = tmp_path / "other.ssp"
    shutil.copyfile(ssp_path, copy)
    out, saved = tmp_path / "out", tmp_path / "run.ckpt"
    assert cli.main(["run", str(ssp_path), "--stop-time", "2", "--out", str(out), "--checkpoint", str(saved),
                     "--no-plot"]) == 0
    first = sorted(path.name for path in out.iterdir())
    (name,) = [name for name in first if name.endswith(".csv") and not name.endswith(".units.csv")]
    assert checkpoint.load(saved).configuration["results"] == name
    other = out / name.replace(ssp_path.stem, "other")
    other.write_text("the other name's results\n")
    capsys.readouterr()
    status = cli.main(["run", str(copy), "--stop-time", "4", "--out", str(out), "--resume", str(saved), "--no-plot"])
    error = capsys.readouterr().err
    assert status == 2, error
    assert error == (f"tethered-pointing: error: --resume {saved}: the checkpoint is of the run whose results are "
                     f"{name!r}, this run's would be {other.name!r}; resume it with the .ssp of that name\n")
    assert other.read_text() == "the other name's results\n"  # nothing written over it, nothing else written
    assert sorted(path.name for path in out.iterdir()) == sorted(first + [other.name])
    # under its own name the same resume goes on
    assert cli.main(["run", str(ssp_path), "--stop-time", "4", "--out", str(out), "--resume", str(saved),
                     "--no-plot"]) == 0


def test_the_api_writes_a_resumed_run_where_its_caller_says(ssp_path, tmp_path):
    # the caller names the file (a resume into another one compares the two runs): the checkpoint records it
    saved = tmp_path / "run.ckpt"
    simulate(ssp_path, stop_time=2, checkpoint=saved, output=tmp_path / "a.csv")
    assert checkpoint.load(saved).configuration["results"] == "a.csv"
    simulate(ssp_path, stop_time=3, resume=saved, output=tmp_path / "b.csv")
    assert (tmp_path / "b.csv").is_file()
    simulate(ssp_path, stop_time=2, checkpoint=tmp_path / "bare.ckpt")
    assert "results" not in checkpoint.load(tmp_path / "bare.ckpt").configuration
