"""The command line's conventions: info, validate, recorded columns, the progress bar, stdout, help, new folders."""
import io
import os
import re
import sys
from pathlib import Path

import pytest

from cosim.recorder import read_csv
from cosim.simulation import simulate
from cosim_cli import batch, main as cli

from archive_edits import _members, _write_zip
from cli_checks import ROOT, _cli, _run


def test_info_lists_variables_units_parameter_sets_and_the_default_experiment(ssp_path, fmu_paths, capsys):
    assert cli.main(["info", str(fmu_paths["Autocollimator"])]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("Autocollimator.fmu: FMI 2.0 co-simulation FMU, model Autocollimator")
    assert "default experiment: start 0 s, stop 500 s, step 0.05 s" in printed
    assert re.search(r"noise_rms +parameter +Real +rad \(arcsec\) +3\.6361", printed)
    assert cli.main(["info", str(ssp_path)]) == 0
    printed = capsys.readouterr().out
    assert "parameter sets (--params): effective_noise (" in printed and "fine_pointing (" in printed
    assert "no_cm_estimation (" in printed
    assert "vehicle.attitude -> sensor.attitude" in printed and "component vehicle: AirBearingVehicle.fmu" in printed
    assert re.search(r"mass +parameter +Real +kg +50", printed)


@pytest.mark.slow
def test_validate_checks_up_to_initialization_and_names_what_fails(ssp_path, fmu_paths, here, capsys):
    for path, verdict in ((fmu_paths["PointingController"], "PointingController.fmu: valid FMI 2.0 co-simulation FMU"),
                          (ssp_path, "tethered_pointing.ssp: valid SSP 1.0, 4 components; it initializes with its "
                                     "default parameters and with each parameter set"),
                          (ROOT / "examples" / "misalignment.toml", "misalignment.toml: valid campaign, 160 runs")):
        assert cli.main(["validate", str(path)]) == 0
        assert capsys.readouterr().out.startswith(verdict)
    members = _members(ssp_path)
    noise = b'<ssv:Parameter name="sensor.noise_rms"><ssv:Real value="3.6361026083215197e-06" unit="rad"/>'
    assert noise in members["resources/no_cm_estimation.ssv"]
    members["resources/no_cm_estimation.ssv"] = members["resources/no_cm_estimation.ssv"].replace(
        noise, b'<ssv:Parameter name="sensor.noise_rms"><ssv:Real value="-1" unit="rad"/>')
    # a negative noise is outside the variable's domain: refused before any FMU is instantiated
    _cli(capsys, ["validate", _write_zip(here / "bad.ssp", members)], "bad.ssp: with parameter set "
         "'no_cm_estimation': parameter set no_cm_estimation: parameter 'sensor.noise_rms': -1.0 is outside the "
         "variable's domain [0.0, 1.0] rad")


def test_output_variables_and_interval_record_the_chosen_columns_and_points_exactly(ssp_path, here, capsys):
    from cosim.recorder import read_csv

    assert cli.main(_run(ssp_path, "--out", "all")) == 0
    assert cli.main(_run(ssp_path, "--out", "some", "--output-variables", "vehicle.attitude", "sensor.in_range",
                         "--output-interval", "0.15")) == 0
    printed = capsys.readouterr().out
    assert "the comparison with the paper and the figure need every output at every step; left out" in printed
    every = (here / "all" / "tethered_pointing-fine_pointing.csv").read_text().splitlines()
    some = (here / "some" / "tethered_pointing-fine_pointing.csv").read_text().splitlines()
    columns = every[0].split(",")
    chosen = [columns.index(name) for name in ("time", "vehicle.attitude", "sensor.in_range")]
    rows = list(range(1, len(every), 3)) + [len(every) - 1]  # every third point, and the last (2 s)
    assert some[0] == "time,vehicle.attitude,sensor.in_range"
    assert some[1:] == [",".join(every[row].split(",")[i] for i in chosen) for row in rows]
    assert len(read_csv(here / "some" / "tethered_pointing-fine_pointing.csv")) == 15
    # the default is untouched: the same bytes as the API's own CSV
    simulate(ssp_path, stop_time=2, output=here / "api.csv")
    assert (here / "api.csv").read_text().splitlines() == every


def test_a_run_shows_a_progress_bar_on_a_terminal_only(ssp_path, here, monkeypatch):
    from cosim import simulation
    from cosim.observers import ProgressBar

    given = []
    real = simulation.Session.simulate
    monkeypatch.setattr(simulation.Session, "simulate",
                        lambda *a, **k: given.append(k["observers"]) or real(*a, **k))
    assert cli.main(_run(ssp_path)) == 0
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    assert cli.main(_run(ssp_path)) == 0
    assert given[0] == [] and [type(o) for o in given[1]] == [ProgressBar]
    assert (given[1][0].start_tick, given[1][0].total) == (0, 40)

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    terminal = Terminal()
    simulate(ssp_path, stop_time=20, observers=[ProgressBar(0, 400, delay=0.0, stream=terminal)])
    assert "tethered-pointing run" in terminal.getvalue() and "step" in terminal.getvalue()


def test_closing_stdout_early_is_not_an_error(ssp_path, here, monkeypatch):
    read, write = os.pipe()
    os.close(read)  # `tethered-pointing run | head -1` once head has gone
    stream = open(write, "w", buffering=1)
    monkeypatch.setattr(sys, "stdout", stream)
    assert cli.main(_run(ssp_path)) == 0
    assert (here / "out" / "tethered_pointing-fine_pointing.csv").exists()
    stream.close()


def test_help_texts_are_plain_text(capsys):
    parser = cli.parser()
    texts = [parser.format_help()] + [sub.format_help() for action in parser._subparsers._group_actions
                                      for sub in action.choices.values()]
    assert len(texts) == 8  # cosim and its seven commands
    for text in texts:
        assert "``" not in text and ":func:" not in text and ":mod:" not in text and ":class:" not in text, text


def test_reproduce_and_bench_write_a_new_folder_never_over_the_committed_ones(ssp_path, here, capsys):
    arguments = cli.parser().parse_args(["reproduce"])
    assert arguments.out is None and cli.parser().parse_args(["bench"]).out is None
    first = batch.new_folder("bench")
    first.mkdir(parents=True)
    second = batch.new_folder("bench")
    assert first.parent == second.parent == Path("cosim-reports") and first != second
    assert first.name.startswith("bench-") and not second.exists()
    first.rmdir()
    Path("cosim-reports").rmdir()
    _cli(capsys, ["reproduce", ssp_path, "--seeds", "0", "--no-progress"], "--seeds 0: need at least one seed")
    assert not Path("cosim-reports").exists()


@pytest.mark.parametrize("arguments, message", [
    (["--cross-check", ""], "--cross-check: an empty path; give the folder to write the cross-check layout in"),
    (["--cross-check", "{out}"], "--cross-check {out}: inside --out {out}, whose fmus/ and ssp/ the build rewrites"),
    (["--cross-check", "{out}/xc"], "--cross-check {out}/xc: inside --out {out}, whose fmus/ and ssp/ the build "
                                    "rewrites"),
])
def test_build_refuses_an_empty_cross_check_or_one_inside_out_before_it_builds(tmp_path, capsys, arguments, message):
    out = tmp_path / "b"
    argv = ["build", "--out", str(out)] + [a.format(out=out) for a in arguments]
    assert cli.main(argv) == 2
    error = capsys.readouterr().err
    assert error.startswith(f"tethered-pointing: error: {message.format(out=out)}") and error.count("\n") == 1
    assert not out.exists()


def test_every_warning_of_ours_is_one_line_once_per_message(monkeypatch, capsys):
    """A campaign printed ShortRunWarning 9 times, each with its Python source line; a CosimWarning was one line."""
    import argparse
    import warnings

    from cosim.errors import CosimWarning
    from cosim_metrics.pointing import ShortRunWarning

    def action(arguments):
        for _ in range(3):  # the same message from one place, then from another
            warnings.warn("the run ends at 200 s, before the window of qbar_rms_20_500 (NaN)", ShortRunWarning)
            warnings.warn("MyController.fmu: parameter 'x'; left out", CosimWarning)
        warnings.warn("the run ends at 200 s, before the window of qbar_rms_20_500 (NaN)", ShortRunWarning)
        return 0

    def parser():
        commands = argparse.ArgumentParser()
        commands.set_defaults(action=action)
        return commands

    monkeypatch.setattr(cli, "parser", parser)
    expected = ("tethered-pointing: warning: the run ends at 200 s, before the window of qbar_rms_20_500 (NaN)\n"
                "tethered-pointing: warning: MyController.fmu: parameter 'x'; left out\n")
    assert cli.main([]) == 0
    assert capsys.readouterr().err == expected
    assert cli.main([]) == 0  # once per command, not once per process
    assert capsys.readouterr().err == expected
