"""The docs' Performance table, generated from the committed benchmark runs ``bench/bench.json`` and ``bench/bench_repeat.json``.

``docs/generated.py`` writes it into the docs' performance page at every build.
"""
from __future__ import annotations

from typing import List, Sequence

from .bench_peers import PEERS, REFERENCE
from .bench_report import NOT_MEASURED, why_not_ranked, peer_ratio, ranked, targets, verdict

__all__ = ["RUNS", "rows"]

#: The committed runs, in column order (the second only where it is committed: a column per run).
RUNS = ("bench.json", "bench_repeat.json")


def _peer_cell(peers: dict, key: str) -> str:
    if key not in peers:
        return NOT_MEASURED
    entry = peers[key]
    if "skipped" in entry:
        return f"did not run: {entry['skipped']}"
    if not ranked(peers, key):
        ratio = "; " + why_not_ranked(entry)
    else:
        value = None if key == REFERENCE[key] else peer_ratio(peers, key, REFERENCE[key])
        ratio = "" if value is None else f"; {value:.2f}× ours"
    runs = entry.get("repetitions", len(entry["runs"]))
    return f"{entry['median']:.3f} ({entry['min']:.2f}–{entry['max']:.2f}, runs: {runs}{ratio})"


def rows(runs: Sequence[dict]) -> List[str]:
    """Each peer's whole run and stepping, then each target of the issue, one column per benchmark run.

    A figure a run's file does not hold (written before the benchmark
    measured it) is :data:`~cosim_tools.bench_report.NOT_MEASURED`.
    """
    names = [name[:-5] for name in RUNS[:len(runs)]]
    header = " | ".join(f"`{name}.md`" for name in names)
    lines = [f"| 500 s of fine pointing, step 0.05 s, one core [s] (spread, runs; ratio to ours with the same "
             f"algorithm) | {header} | target |", "|---" * (len(runs) + 2) + "|"]
    for key, label in PEERS.items():
        lines.append(f"| {label} | {' | '.join(_peer_cell(run['peers'], key) for run in runs)} | |")
        if any("step" in run["peers"].get(key, {}) for run in runs):
            steps = " | ".join(f"{run['peers'][key]['step']:.3f}" if "step" in run["peers"].get(key, {})
                               else NOT_MEASURED for run in runs)
            lines.append(f"| … its stepping alone | {steps} | |")
    for measured in zip(*(targets(run) for run in runs)):  # one target, as each run measured it
        cells = []
        for row in measured:
            value = row["note"] if row["value"] is None else f"{row['value']:.2f}"
            cells.append(value if row["met"] in (True, None) else f"**{value}**")
        lines.append(f"| {measured[0]['what']} | {' | '.join(cells)} | "
                     f"{verdict([row['met'] for row in measured], names, measured[0]['bound'])} |")
    return lines
