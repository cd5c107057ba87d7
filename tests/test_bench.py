"""The benchmark runs in quick mode, every peer either ran or says why not (its figures are never asserted), and its
pure functions (ratios, ranking, verdicts, tables) give known answers on made-up numbers."""
import json
from pathlib import Path

import numpy as np
import pytest

from cosim_cli import main as cli
from cosim_tools import bench_readme
from cosim_tools.bench_ab import LABORATORY, SYSTEMS, ab_stepping
from cosim_tools.bench_peers import PARTS, PEERS, paired_ratio, same_trajectory
from cosim_tools.bench_report import NOT_MEASURED, _fmus_ab, markdown, peer_ratio, ranked, targets, verdict
from cosim_tools.bench_startup import INTERPRETER, median_run


@pytest.mark.slow
def test_quick_benchmark_runs_every_peer_or_says_why(ssp_path, tmp_path, capsys):
    status = cli.main(["bench", str(ssp_path), "--out", str(tmp_path), "--quick", "--repetitions", "1",
                       "--no-campaign", "--soak-hours", "0.05"])
    assert status == 0
    results = json.loads((tmp_path / "bench.json").read_text())
    table = (tmp_path / "bench.md").read_text()
    assert set(results["peers"]) == set(PEERS)
    for key, entry in results["peers"].items():
        ran = entry.get("median", 0) > 0 and len(entry["runs"]) == entry["repetitions"] == 1
        reason = entry.get("skipped", "")
        assert ran != bool(reason), (key, entry)
        assert f"| {PEERS[key]} | " + (f"did not run: {reason}" if reason else "1 |") in table
        if ran:  # every peer's parts: setup, stepping and what follows make up its whole
            assert 0 < entry["step"] < entry["median"] and entry["load_init"] > 0, key
            assert sum(entry[part] for part in PARTS) == pytest.approx(entry["median"]), key
    for key in ("lean_floor", "master_attitude", "master_multirate", "master_python_loop"):  # ours, bit for bit
        assert results["peers"][key]["trajectory"]["same"], key
    check = results["ecos_check"]
    assert "skipped" in check or (check["steps"] == 400 and not check["differing_steps_with_ecos_parameters"])
    process = results["process"]
    assert process["csv_rows"] == 401  # --quick: 20 s
    # the test's .ssp is not the checkout's build: the README's command is not run (nothing built into the checkout)
    assert "is not the build that `tethered-pointing run` uses" in process["cosim_run_checkout"]["skipped"]
    assert set(results["startup"]) == {"usual", "first_run_on_the_machine"}
    for costs in results["startup"].values():
        assert costs["stepping, rows recorded and streamed to the CSV"] > 0
        assert costs[INTERPRETER] > 0  # the child's parts are inside its whole process
    assert "compile the stepping loop (once per machine)" in results["startup"]["first_run_on_the_machine"]
    assert set(results["throughput"]["by_workers"]) == {"1", "2"}
    assert all(row["same_table"] and row["command_runs_per_second"] > 0
               for row in results["throughput"]["by_workers"].values())
    assert {"ours"} <= set(results["scaling"]["fit_by_loops"])
    assert {"set_real_8_ns", "get_real_8_ns", "do_step_ns"} <= set(results["boundary"]["ours"])
    assert {"set_float64_8_ns", "get_float64_8_ns", "do_step_ns"} <= set(results["boundary"]["ours_fmi3"])
    assert "| this project's, FMI 3.0 (fmu_runtime/fmi3_python.c) | " in table
    assert results["soak"]["missed_samples"] == 0
    out = capsys.readouterr().out
    assert "| target | measured | bound | met |" in table and "| target | measured | bound | met |" in out
    assert out.rstrip().endswith(f"tethered-pointing bench: wrote {tmp_path / 'bench.md'} and {tmp_path / 'bench.json'}")


def test_paired_ratio_pairs_runs_of_the_same_repetition():
    # a machine twice as slow in the second repetition slows both peers: the pairs still say 0.5
    assert paired_ratio([1.0, 2.0, 1.0], [2.0, 4.0, 2.0]) == 0.5
    # a peer that ran fewer repetitions pairs with the same first ones
    assert paired_ratio([1.0, 3.0, 9.0], [2.0, 3.0]) == 0.75


def test_same_trajectory_is_bit_for_bit_at_every_point_given():
    ours = np.array([1.0, 2.0, 3.0])
    assert same_trajectory(ours.copy(), ours)["same"]
    assert same_trajectory([np.nan, 2.0, 3.0], ours)["same"]  # a peer without the initial point
    clock = same_trajectory([1.0, 2.0, 3.0 + 2 ** -51], ours)  # another clock's round-off: the same algorithm
    assert not clock["same"] and clock["round_off"] and clock["max_difference"] == 2 ** -51
    differs = same_trajectory([1.0, 2.0, 3.0 + 1e-6], ours)  # a coupling error's size
    assert not differs["same"] and not differs["round_off"] and differs["ours_at_stop"] == 3.0
    assert not same_trajectory([1.0, 2.0], ours)["round_off"]


def _peer(runs, steps, **more):
    return {"median": float(np.median(runs)), "min": min(runs), "max": max(runs), "runs": runs,
            "repetitions": len(runs), "load_init": 0.01, "step": float(np.median(steps)), "terminate": 0.0,
            "step_runs": steps, **more}


SAME = {"trajectory": {"same": True, "round_off": True, "at_stop": 1.0, "ours_at_stop": 1.0, "max_difference": 0.0}}
CLOCK = {"trajectory": {"same": False, "round_off": True, "at_stop": 1.0, "ours_at_stop": 1.0,
                        "max_difference": 1e-18}}
DIFFERS = {"trajectory": {"same": False, "round_off": False, "at_stop": 2.0, "ours_at_stop": 1.0,
                          "max_difference": 1.0}}


def _results():
    """A made-up benchmark: every ratio below is known."""
    peers = {"master": _peer([1.0, 2.0, 1.0], [0.8, 1.6, 0.8]),
             "lean_floor": _peer([0.9, 1.6, 0.8], [0.8, 1.6, 0.4], **SAME),
             "master_jacobi": _peer([1.0, 1.0, 1.0], [0.9, 0.9, 0.9]),
             "ecos_one_core": _peer([2.0, 2.0, 4.0], [1.0, 1.8, 1.8]),
             "libcosim": _peer([5.0], [4.0], **CLOCK),
             "fmpy_simulate_ssp": _peer([3.0], [2.5], **DIFFERS),
             "master_multirate": _peer([1.0], [0.8]),  # its trajectory not checked
             "ecos_default": {"skipped": "ecospy is not installed (pip install ecospy)"}}
    process = {"cosim_run_no_plot": {"median": 2.5, "min": 2.0, "max": 3.0, "runs": [2.0, 3.0]},
               "cosim_run_checkout": {"median": 3.0, "min": 2.6, "max": 3.3, "runs": [2.6, 3.3]},
               "python_c_pass": {"median": 0.04, "min": 0.04, "max": 0.04, "runs": [0.04, 0.04]}, "csv_rows": 11}
    throughput = {"runs": 8, "stop_time": 200.0, "rounds": 3, "stepping_seconds": 0.1,
                  "by_workers": {"1": {"runs_per_second": 9.0, "command_runs_per_second": 6.0, "stepping_seconds": 0.1,
                                       "per_worker_over_stepping_rate": 0.9, "same_table": True},
                                 "2": {"runs_per_second": 17.0, "command_runs_per_second": 10.0,
                                       "stepping_seconds": 0.1, "per_worker_over_stepping_rate": 0.85,
                                       "same_table": True}},
                  "speedup": {"1": 1.0, "2": 1.9}}
    return {"peers": peers, "process": process, "throughput": throughput, "stop_time": 500.0}


def test_peer_ratio_pairs_the_runs_and_ranks_only_the_same_trajectory():
    peers = _results()["peers"]
    assert peer_ratio(peers, "master", "lean_floor") == pytest.approx(1.25)  # 1/0.9, 2/1.6, 1/0.8
    assert peer_ratio(peers, "master", "lean_floor", "step_runs") == 1.0  # 1, 1, 2
    assert peer_ratio(peers, "master_jacobi", "ecos_one_core") == 0.5
    assert peer_ratio(peers, "master_jacobi", "ecos_one_core", "step_runs") == pytest.approx(0.5)  # .9, .5, .5
    assert peer_ratio(peers, "master_jacobi", "libcosim") == 0.2
    assert [ranked(peers, key) for key in ("master", "ecos_one_core", "libcosim", "fmpy_simulate_ssp",
                                            "master_multirate", "ecos_default")] == [True, True, True, False, False,
                                                                                     False]
    assert peer_ratio(peers, "master", "fmpy_simulate_ssp") is None
    assert peer_ratio(peers, "master", "ecos_default") is None


def test_targets_of_made_up_numbers():
    rows = {row["what"]: row for row in targets(_results())}
    floor = rows["our Gauss-Seidel run / the lean floor's, whole run"]
    assert floor["value"] == pytest.approx(1.25) and floor["met"] is False and floor["bound"] == "≤ 1.2"
    assert rows["our Gauss-Seidel stepping / the lean floor's stepping"]["met"] is True
    assert rows["our Jacobi run / Ecos's (Jacobi), one core, whole run"]["met"] is True
    stepping = rows["our Jacobi stepping / Ecos's stepping, one core"]
    assert stepping["bound"] is None and stepping["met"] is None and stepping["value"] == pytest.approx(0.5)
    ssp = rows["our run / fmpy simulate_ssp's"]
    assert ssp["value"] is None and ssp["note"] == "not ranked: its trajectory differs"
    readme = rows["`tethered-pointing run --no-plot` in a checkout / `tethered-pointing run SSP --no-plot`, processes"]
    assert readme["value"] == pytest.approx(1.2) and readme["met"] is True  # 2.6/2.0 and 3.3/3.0
    assert rows["`tethered-pointing run SSP --no-plot` process / our in-process run"]["value"] == 2.5 / 1.0
    assert rows["runs/s of 2 workers / of 1"]["value"] == 1.9


def test_verdict_over_runs():
    names = ["bench", "bench_repeat"]
    assert verdict([True, True], names, "≤ 1") == "≤ 1: met"
    assert verdict([False, False], names, "≤ 1") == "≤ 1: **not met**"
    assert verdict([True, False], names, "≤ 1") == "≤ 1: met in `bench`"
    assert verdict([None, True], names, "≤ 1") == "≤ 1: met in `bench_repeat`"
    assert verdict([None, None], names, "≤ 1") == f"≤ 1: {NOT_MEASURED}"
    assert verdict([None, None], names, None) == "no target"


def test_the_peers_table_labels_what_is_not_ranked_and_what_is_computed():
    results = _results()
    results.update(machine={"cpu": "a CPU", "cores": 2, "memory_gib": 1.0, "system": "Linux", "python": "CPython",
                            "compiled_loop": "yes", "load_average_at_start": [0, 0, 0],
                            "load_average_at_end": [0, 0, 0]},
                   step_size=0.05, cpu=0, ecos_check={"skipped": "no Ecos"},
                   startup={"usual": {"import numpy": 0.05, "the run": 0.1, INTERPRETER: 0.02}},
                   csv={"with": {"median": 0.2, "runs": [0.2]}, "without": {"median": 0.15, "runs": [0.15]}},
                   scaling={"repetitions": 3, "seconds_by_duration": {"ours": {"1": 1.0, "2": 2.0}},
                            "fit_by_duration": {"ours": {"fixed": 0.0, "slope": 1.0, "max_relative_residual": 0.0}},
                            "seconds_by_loops": {"ours": {"1": 1.0}},
                            "fit_by_loops": {"ours": {"fixed": 0.0, "slope": 1.0, "max_relative_residual": 0.0}}},
                   accuracy={"step_size": 0.05, "reference_step": 0.005, "max_attitude_difference_arcsec": 0.5,
                             "rms_attitude_difference_arcsec": 0.05},
                   boundary={"calls": 1, "ours": {"error": ["none"]}, "pythonfmu": {"error": ["none"]},
                             "ours_fmi3": {"set_float64_8_ns": 640.4, "get_float64_8_ns": 480.6, "do_step_ns": 1600.4}})
    table = markdown(results)
    lines = {line.split(" | ")[0][2:]: line for line in table.splitlines() if line.startswith("| ")}
    assert "| 2.000 (2.000–4.000) | 0.010 | 1.800 | " in lines[PEERS["ecos_one_core"]]
    assert lines[PEERS["ecos_one_core"]].endswith("| 2.00 | 2.00 | see the check below |")  # against our Jacobi
    assert lines[PEERS["lean_floor"]].endswith("| 0.80 | 1.00 | ours bit for bit |")
    assert "| not ranked | not ranked | **differs**: `vehicle.attitude` 2.0 rad at 500 s, ours 1.0 (at most 1 rad " \
        "apart) |" in lines[PEERS["fmpy_simulate_ssp"]]
    assert lines[PEERS["master_multirate"]].endswith("| not ranked | not ranked | not checked |")
    assert lines[PEERS["libcosim"]].endswith("| 5.00 | 4.44 | ours to round-off (at most 1e-18 rad apart) |")
    assert lines["the whole process"] == "| the whole process | 170 |"  # the parts add up
    assert "computed: speed-up at equal stepping speed" in table
    assert "| 2 | 17.00 | 10.00 | 0.100 | 0.85 | 1.90 | yes | 1.89 |" in table  # 2 × 0.85 / 0.9, computed
    # the boundary rows: FMI 3.0 beside FMI 2.0, its own keys in the same columns
    assert lines["this project's, FMI 3.0 (fmu_runtime/fmi3_python.c)"].endswith(" | 640 | 481 | 1600 |")
    assert lines["this project's, FMI 2.0 (fmu_runtime/fmi2_python.c)"].endswith(" | did not run: none |  |  |")


def test_a_benchmark_file_without_the_new_figures_says_not_measured_yet():
    results = _results()
    del results["peers"]["lean_floor"], results["process"]["cosim_run_checkout"]
    table = "\n".join(bench_readme.rows([results]))
    assert f"| {PEERS['lean_floor']} | {NOT_MEASURED} | |" in table
    assert f"| our Gauss-Seidel run / the lean floor's, whole run | {NOT_MEASURED} | ≤ 1.2: {NOT_MEASURED} |" in table
    assert "| 3.000 (3.00–3.00, runs: 1; not ranked: its trajectory differs) |" in table
    assert "| 2.000 (2.00–4.00, runs: 3; 2.00× ours) |" in table  # Ecos against our Jacobi master


def test_median_run_takes_one_run_so_that_its_parts_add_up():
    runs = [{"a": 0.1, "b": 0.2, "whole": 0.5}, {"a": 0.3, "b": 0.1, "whole": 0.9}, {"a": 0.2, "b": 0.2, "whole": 0.6}]
    assert median_run(runs) == {"a": 0.2, "b": 0.2, INTERPRETER: pytest.approx(0.2)}
    assert median_run(runs[:2]) == {"a": 0.1, "b": 0.2, INTERPRETER: pytest.approx(0.2)}  # the lower middle


def test_the_campaign_file_of_the_whole_command_is_the_campaign(tmp_path):
    from dataclasses import replace

    from cosim_campaign.spec import load_campaign
    from cosim_tools.bench import THROUGHPUT_CAMPAIGN
    from cosim_tools.bench_campaign import command_file

    plan = replace(load_campaign(THROUGHPUT_CAMPAIGN), runs=4)
    copy = load_campaign(command_file(plan, tmp_path / "lab.ssp", tmp_path))
    assert copy.runs == 4 and copy.ssp_path == (tmp_path / "lab.ssp").resolve()
    assert replace(copy, runs=plan.runs, ssp_path=None, source=plan.source, output=plan.output) == \
        replace(plan, runs=plan.runs, ssp_path=None)


def test_the_docs_performance_rows_are_the_committed_runs():
    run = json.loads((Path(__file__).resolve().parent.parent / "bench" / bench_readme.RUNS[0]).read_text())
    table = "\n".join(bench_readme.rows([run]))
    for row in targets(run):
        assert f"| {row['what']} |" in table


def test_the_benchmarks_campaign_is_package_data_not_the_checkouts_examples():
    # an installed package has no examples/: `tethered-pointing bench` read site-packages/examples/throughput.toml
    import cosim_tools
    from cosim_campaign.spec import load_campaign
    from cosim_tools.bench import THROUGHPUT_CAMPAIGN

    assert THROUGHPUT_CAMPAIGN.parent == Path(cosim_tools.__file__).resolve().parent
    assert load_campaign(THROUGHPUT_CAMPAIGN).name == "throughput"
    pyproject = (Path(__file__).resolve().parent.parent / "pyproject.toml").read_text()
    assert '"throughput.toml"' in pyproject.split("[tool.setuptools.package-data]")[1].split("cosim_tools =")[1].split("\n")[0]


def test_a_failed_benchmark_leaves_no_empty_dated_folder(ssp_path, tmp_path, monkeypatch):
    from cosim.errors import CosimError
    from cosim_tools import bench

    def fails(*arguments, **keywords):
        raise CosimError("throughput.toml: no such campaign file")

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(bench, "run_benchmark", fails)
    with pytest.raises(CosimError):
        cli.bench_command(cli.parser().parse_args(["bench", str(ssp_path), "--quick"]))
    assert list(tmp_path.iterdir()) == []  # neither cosim-reports/bench-DATE-TIME nor cosim-reports/
    kept = tmp_path / "mine"
    kept.mkdir()
    with pytest.raises(CosimError):
        cli.bench_command(cli.parser().parse_args(["bench", str(ssp_path), "--quick", "--out", str(kept)]))
    assert kept.is_dir()  # a folder the user had is the user's


def test_the_fmus_ab_row_and_table_of_made_up_numbers():
    results = _results()
    rows = {row["what"]: row for row in targets(results)}
    absent = rows["stepping of our FMUs / of a baseline's, the same master (A/B)"]
    assert absent["value"] is None and absent["note"] == f"{NOT_MEASURED} (bench --baseline REV)"
    system = {"parameter_set": None, "repetitions": 3, "step_A_median": 1.0, "step_B_median": 0.6,
              "step_ratio": 0.6, "step_ratio_quartiles": [0.55, 0.6, 0.7], "step_ratio_range": [0.5, 0.75],
              "whole_ratio": 0.7, "cpu_ratio": 0.72}
    results["fmus_ab"] = {"revision": "main", "systems": {"tethered_pointing.ssp": system}}
    row = {row["what"]: row for row in targets(results)}["stepping of our FMUs / of main's, the same master (A/B)"]
    assert row["value"] == 0.6 and row["met"] is True and row["bound"] == "≤ 0.65"
    assert "| tethered_pointing.ssp (its default set) | 3 | 1.000 | 0.600 | 0.600 (0.550–0.700; 0.500–0.750) | " \
        "0.700 | 0.720 |" in _fmus_ab(results["fmus_ab"])


def test_an_ab_of_two_builds_pairs_their_runs_and_refuses_a_different_trajectory(built, tmp_path):
    folder = Path(built[1]).parent
    report = ab_stepping(folder, folder, repetitions=2, stop_time=1.0)
    assert set(report) == set(SYSTEMS)  # the builder writes both systems beside each other
    for row in report.values():
        assert len(row["step_runs"]["A"]) == len(row["step_runs"]["B"]) == 2
        assert row["step_ratio"] == paired_ratio(row["step_runs"]["B"], row["step_runs"]["A"])
    other = tmp_path / "other"
    other.mkdir()
    (other / LABORATORY).write_bytes((folder / "kite_orbit.ssp").read_bytes())  # another system under its name
    with pytest.raises(ValueError, match="tethered_pointing.ssp: B's trajectory is not A's bit for bit"):
        ab_stepping(folder, other, repetitions=1, stop_time=1.0)


def test_a_baseline_that_names_no_commit_or_no_checkout_is_refused_before_anything_runs(ssp_path, tmp_path, capsys,
                                                                                         monkeypatch):
    out = tmp_path / "out"
    assert cli.main(["bench", str(ssp_path), "--out", str(out), "--baseline", "no-such-revision"]) == 2
    assert capsys.readouterr().err.startswith("tethered-pointing: error: --baseline no-such-revision: not a commit "
                                              "of the checkout ")
    assert not out.exists()  # nothing measured, no folder left
    import cosim_build.builder as builder

    monkeypatch.setattr(builder, "CHECKOUT", None)
    assert cli.main(["bench", str(ssp_path), "--out", str(out), "--baseline", "main"]) == 2
    assert "--baseline main: an A/B builds the revision's FMUs from a git checkout; this package is installed" \
        in capsys.readouterr().err
