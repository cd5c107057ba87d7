"""The benchmark runs in quick mode, and every peer either ran or says why not (its figures are never asserted)."""
import json

from cosim_cli import main as cli
from cosim_tools.bench_peers import PEERS


def test_quick_benchmark_runs_every_peer_or_says_why(ssp_path, tmp_path, capsys):
    status = cli.main(["bench", str(ssp_path), "--out", str(tmp_path), "--quick", "--repetitions", "1",
                       "--no-campaign", "--soak-hours", "0.05"])
    assert status == 0
    results = json.loads((tmp_path / "bench.json").read_text())
    table = (tmp_path / "bench.md").read_text()
    assert set(results["peers"]) == set(PEERS)
    for key, entry in results["peers"].items():
        ran = entry.get("median", 0) > 0 and len(entry["runs"]) == 1
        reason = entry.get("skipped", "")
        assert ran != bool(reason), (key, entry)
        assert f"| {PEERS[key]} | " + (f"did not run: {reason}" if reason else "") in table
    # our master's parts: the stepping alone is a part of the whole
    assert 0 < results["peers"]["master"]["step"] < results["peers"]["master"]["median"]
    check = results["ecos_check"]
    assert "skipped" in check or (check["steps"] == 400 and not check["differing_steps_with_ecos_parameters"])
    assert results["process"]["csv_rows"] == 1001
    for costs in results["startup"].values():
        assert costs["stepping, rows recorded and streamed to the CSV"] > 0
    assert "compile the stepping loop (once per machine)" in results["startup"]["first_run_on_the_machine"]
    assert set(results["throughput"]["by_workers"]) == {"1", "2"}
    assert all(row["same_table"] for row in results["throughput"]["by_workers"].values())
    assert {"ours"} <= set(results["scaling"]["fit_by_loops"])
    assert {"set_real_8_ns", "get_real_8_ns", "do_step_ns"} <= set(results["boundary"]["ours"])
    assert results["soak"]["missed_samples"] == 0
    assert "| target | measured | bound | met |" in table and "ratio to ours" in capsys.readouterr().out


def test_paired_ratio_pairs_runs_of_the_same_repetition():
    from cosim_tools.bench_peers import paired_ratio

    # a machine twice as slow in the second repetition slows both peers: the pairs still say 0.5
    assert paired_ratio([1.0, 2.0, 1.0], [2.0, 4.0, 2.0]) == 0.5
    # a peer that ran fewer repetitions pairs with the same first ones
    assert paired_ratio([1.0, 3.0, 9.0], [2.0, 3.0]) == 0.75


def test_readme_performance_rows_are_the_committed_runs():
    from cosim_tools import bench_readme
    from cosim_tools.bench_report import targets

    assert bench_readme.update_readme(check=True), "run python -m cosim_tools.bench_readme"
    run = json.loads((bench_readme.ROOT / "bench" / bench_readme.RUNS[0]).read_text())
    table = "\n".join(bench_readme.rows([run]))
    for row in targets(run):
        assert f"| {row['what']} |" in table
