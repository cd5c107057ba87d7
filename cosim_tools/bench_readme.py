"""The README's Performance table, generated from the two committed benchmark runs ``bench/bench.json`` and ``bench/bench_repeat.json``.

``python -m cosim_tools.bench_readme`` rewrites the part of README.md
between the markers below; ``--check`` exits 1 when it is not current.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import List, Sequence

from cosim_experiments.readme_rows import command, replace_section

from .bench_peers import PEERS, REFERENCE
from .bench_report import NOT_MEASURED, why_not_ranked, peer_ratio, ranked, targets, verdict

__all__ = ["BEGIN", "END", "RUNS", "rows", "update_readme"]

ROOT = Path(__file__).resolve().parent.parent
BEGIN = "<!-- performance rows: generated from bench/*.json by python -m cosim_tools.bench_readme -->"
END = "<!-- end of performance rows -->"
#: The committed runs, in column order.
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


def update_readme(readme: Path = ROOT / "README.md", folder: Path = ROOT / "bench", check: bool = False) -> bool:
    """Rewrite (or with ``check`` compare) the rows between :data:`BEGIN` and :data:`END`; True when current."""
    runs = [json.loads((folder / name).read_text(encoding="utf-8")) for name in RUNS]
    return replace_section(readme, BEGIN, END, rows(runs), check)


if __name__ == "__main__":
    status = command(None, __doc__.splitlines()[0], update_readme, "cosim_tools.bench_readme")
    if status == 0 and "--check" not in sys.argv[1:]:
        print(f"the Performance rows of {ROOT / 'README.md'} are those of {', '.join(f'bench/{name}' for name in RUNS)}")
    sys.exit(status)
