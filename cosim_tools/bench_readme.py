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

from .bench_peers import PEERS, paired_ratio
from .bench_report import targets

__all__ = ["BEGIN", "END", "RUNS", "rows", "update_readme"]

ROOT = Path(__file__).resolve().parent.parent
BEGIN = "<!-- performance rows: generated from bench/*.json by python -m cosim_tools.bench_readme -->"
END = "<!-- end of performance rows -->"
#: The committed runs, in column order.
RUNS = ("bench.json", "bench_repeat.json")


def _peer_cell(entry: dict, ours: dict) -> str:
    if "skipped" in entry:
        return f"did not run: {entry['skipped']}"
    ratio = "" if entry is ours else f"; {paired_ratio(entry['runs'], ours['runs']):.2f}× ours"
    return f"{entry['median']:.3f} ({entry['min']:.2f}–{entry['max']:.2f}{ratio})"


def rows(runs: Sequence[dict]) -> List[str]:
    """Each peer's whole run and stepping, then each target of the issue, one column per benchmark run."""
    header = " | ".join(f"`{name[:-5]}.md`" for name in RUNS[:len(runs)])
    lines = [f"| 500 s of fine pointing, step 0.05 s, one core [s] (spread; ratio) | {header} | target |",
             "|---" * (len(runs) + 2) + "|"]
    for key, label in PEERS.items():
        if not any(key in run["peers"] for run in runs):
            continue
        cells = [_peer_cell(run["peers"][key], run["peers"]["master"]) if key in run["peers"] else "—"
                 for run in runs]
        lines.append(f"| {label} | {' | '.join(cells)} | |")
        if all("step" in run["peers"].get(key, {}) for run in runs):
            steps = " | ".join(f"{run['peers'][key]['step']:.3f}" for run in runs)
            lines.append(f"| … its stepping alone | {steps} | |")
    for measured in zip(*(targets(run) for run in runs)):  # one target, as each run measured it
        cells = []
        for row in measured:
            value = "not measured" if row["value"] is None else f"{row['value']:.2f}"
            cells.append(value if row["met"] in (True, None) else f"**{value}**")
        met = [row["met"] for row in measured]
        verdict = "met" if all(met) else ("**not met**" if not any(met) else "met in " + " and ".join(
            f"`{name[:-5]}`" for name, ok in zip(RUNS, met) if ok))
        lines.append(f"| {measured[0]['what']} | {' | '.join(cells)} | {measured[0]['bound']}: {verdict} |")
    return lines


def update_readme(readme: Path = ROOT / "README.md", folder: Path = ROOT / "bench", check: bool = False) -> bool:
    """Rewrite (or with ``check`` compare) the rows between :data:`BEGIN` and :data:`END`; True when current."""
    runs = [json.loads((folder / name).read_text(encoding="utf-8")) for name in RUNS]
    return replace_section(readme, BEGIN, END, rows(runs), check)


if __name__ == "__main__":
    sys.exit(command(None, __doc__.splitlines()[0], update_readme, "cosim_tools.bench_readme"))
