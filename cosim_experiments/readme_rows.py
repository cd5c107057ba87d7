"""The README's "Paper against simulation" rows, generated from the committed reports/paper_comparison.json.

``python -m cosim_experiments.readme_rows`` rewrites the part of README.md
between the markers below; ``--check`` exits 1 when it is not current.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Dict, List

from .findings import TITLES
from .markdown import cell, number

__all__ = ['BEGIN', 'END', 'EXPERIMENTS', 'command', 'replace_section', 'rows', 'update_readme']

ROOT = Path(__file__).resolve().parent.parent
BEGIN = "<!-- paper rows: generated from reports/paper_comparison.json by python -m cosim_experiments.readme_rows -->"
END = "<!-- end of paper rows -->"
#: The records the README shows: every quantity of the paper's tables and Figs. 9 and 10, and the 1 % claim.
EXPERIMENTS = ("Fig. 9", "Table 1", "Table 2", "Fig. 10", "1 % misalignment")


def rows(records: List[Dict[str, object]]) -> List[str]:
    """The Markdown table of the chosen records, each difference beyond 10 % linked to its finding."""
    seeds = max((record["seeds"] for record in records), default=0)
    lines = [f"| quantity (arcsec, mm, s, Hz) | paper | simulation (mean ± spread, {seeds} seeds) | ratio | why |",
             "|---|---|---|---|---|"]
    for record in records:
        if not record["experiment"].startswith(EXPERIMENTS) or record["paper"] is None:
            continue
        finding = record["finding"]
        why = (f"[F{list(TITLES).index(finding) + 1}](reports/REPORT.md#f{list(TITLES).index(finding) + 1})"
               if finding else "")
        simulated = cell(record) if record["simulated_mean"] is not None else "diverged or did not finish"
        lines.append(f"| {record['experiment']}: {record['quantity']} | {number(record['paper'])} | {simulated} | "
                     f"{number(record['ratio'])} | {why} |")
    return lines


def replace_section(readme: Path, begin: str, end: str, lines: List[str], check: bool = False) -> bool:
    """Rewrite (or with ``check`` compare) the text of ``readme`` between ``begin`` and ``end``; True when current."""
    text = readme.read_text(encoding="utf-8")
    start, stop = text.index(begin) + len(begin), text.index(end)
    table = "\n" + "\n".join(lines) + "\n"
    current = text[start:stop] == table
    if not check and not current:
        readme.write_text(text[:start] + table + text[stop:], encoding="utf-8")
    return current


def command(argv, description: str, update, module: str) -> int:
    """The command line of a README generator: ``update(check=...)``, and with ``--check`` exit 1 when stale."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--check", action="store_true", help="exit 1 if the README's rows are not current")
    arguments = parser.parse_args(argv)
    current = update(check=arguments.check)
    if arguments.check and not current:
        print(f"README.md: rows are not current; run python -m {module}", file=sys.stderr)
        return 1
    return 0


def update_readme(readme: Path = ROOT / "README.md", comparison: Path = ROOT / "reports" / "paper_comparison.json",
                  check: bool = False) -> bool:
    """Rewrite (or with ``check`` compare) the rows between :data:`BEGIN` and :data:`END`; True when current."""
    records = json.loads(comparison.read_text(encoding="utf-8"))
    return replace_section(readme, BEGIN, END, rows(records), check)


if __name__ == "__main__":
    sys.exit(command(None, __doc__.splitlines()[0], update_readme, "cosim_experiments.readme_rows"))
