"""The docs' generated pages: written from the code and the committed results at every build, never by hand.

A Sphinx extension (``docs/conf.py`` loads it): the CLI reference from the
argument parser, the campaign-file reference from the tables that check a
campaign file, the FMUs' variables from their declarations, the paper rows
from ``reports/paper_comparison.json``, the findings' headlines and the KITE
section's tables from ``reports/REPORT.md`` and the performance rows from
``bench/*.json``.  Each page is one function returning reStructuredText, so a
test can read it without building the docs.
"""
from __future__ import annotations

import argparse
import json
import re
from pathlib import Path
from typing import Dict, Sequence

ROOT = Path(__file__).resolve().parent.parent

__all__ = ["PAGES", "REPORT", "campaign_reference", "cli_reference", "findings", "kite_tables", "list_table",
           "paper_rows", "performance_rows", "report_section", "substitutions", "variables", "setup"]

#: The committed report, which the paper page links and takes its findings and KITE tables from.
REPORT = ROOT / "reports" / "REPORT.md"

_WORDS = ("no", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten")


def _escape(text: str) -> str:
    """Text as reStructuredText shows it literally (no emphasis, no references, no substitutions)."""
    return re.sub(r"([\\*`|_])", r"\\\1", text)


def _inline(text: str) -> str:
    """Markdown inline text as reStructuredText: a link ``[text](target)`` to an absolute ``target`` stays a link,
    to a path of the checkout (or an anchor) becomes its bare text (the docs are read apart from it);
    ``**x**`` is strong and ```x``` literal; the rest is shown as it is."""
    parts = re.split(r"(`[^`]+`|\*\*[^*]+\*\*|\[[^\]]+\]\([^)]+\))", text)
    out = []
    for part in parts:
        if part.startswith("`") and part.endswith("`"):
            out.append(f"``{part[1:-1]}``")
        elif part.startswith("**") and part.endswith("**"):
            out.append(f"**{part[2:-2]}**")
        elif part.startswith("["):
            label, target = re.fullmatch(r"\[([^\]]+)\]\(([^)]+)\)", part).groups()
            out.append(f"`{_escape(label)} <{target}>`__" if "://" in target else _escape(label))
        else:
            out.append(_escape(part))
    return " ".join(piece for piece in "".join(out).split())


def list_table(lines: Sequence[str]) -> str:
    """A Markdown table (``| a | b |`` lines, the second the rule) as a reStructuredText list-table, each cell's
    inline markup as :func:`_inline` converts it."""
    rows = [[cell.strip() for cell in line.strip().strip("|").split("|")] for line in lines]
    header, body = rows[0], rows[2:]
    table = [".. list-table::", "   :header-rows: 1", ""]
    for row in [header] + body:
        table.append(f"   * - {_inline(row[0]) or chr(92) + ' '}")
        table += [f"     - {_inline(value) or chr(92) + ' '}" for value in row[1:]]
    return "\n".join(table) + "\n"


def report_section(heading: str, report: str) -> str:
    """The section of the Markdown ``report`` whose ``## `` heading contains ``heading``, up to the next one."""
    sections = re.split(r"^(?=## )", report, flags=re.M)
    found = [section for section in sections if section.startswith("## ") and heading in section.splitlines()[0]]
    if len(found) != 1:
        raise ValueError(f"{REPORT.name}: {len(found)} sections headed '... {heading} ...', expected one")
    return found[0]


def findings(report: str) -> str:
    """Each finding of the report (``<a id="fN"></a>**FN. headline**``) as a list item of its number and headline."""
    found = re.findall(r'<a id="f\d+"></a>\*\*(F\d+)\. ([^*]+)\*\*', report_section("Findings", report))
    if not found:
        raise ValueError(f"{REPORT.name}: no finding in its Findings section")
    return "".join(f"- **{number}.** {_inline(headline)}\n" for number, headline in found)


def kite_tables(report: str) -> str:
    """Every table of the report's KITE section, in its order."""
    lines = report_section("KITE", report).splitlines()
    tables, current = [], []
    for line in lines + [""]:
        if line.startswith("|"):
            current.append(line)
        elif current:
            tables.append(list_table(current))
            current = []
    if not tables:
        raise ValueError(f"{REPORT.name}: no table in its KITE section")
    return "\n".join(tables)


def _subcommands(parser: argparse.ArgumentParser) -> Dict[str, argparse.ArgumentParser]:
    (commands,) = [action for action in parser._actions if isinstance(action, argparse._SubParsersAction)]
    return dict(commands.choices)


def _argument(action: argparse.Action) -> str:
    if not action.option_strings:
        return action.metavar or action.dest
    if action.nargs == 0:
        return ", ".join(action.option_strings)
    metavar = action.metavar or action.dest.upper()
    repeated = " ..." if action.nargs in ("+", "*") else ""
    return ", ".join(f"{option} {metavar}{repeated}" for option in action.option_strings)


def _help(action: argparse.Action, prog: str) -> str:
    text = (action.help or "") % {"default": action.default, "prog": prog}
    if action.choices and not isinstance(action, argparse._SubParsersAction):
        text += f" (one of: {', '.join(action.choices)})"
    if "append" in type(action).__name__.lower() and "repeat" not in text:
        text += "; may be given more than once"
    return text


def cli_reference(parser: argparse.ArgumentParser) -> str:
    """Every command of ``parser``: its usage, its description and each argument with its help, in parser order."""
    prog = parser.prog
    title = f"The ``{prog}`` command"
    lines = [title, "=" * len(title), "", "Generated from the argument parser (``cosim_cli/main.py``) at every build.",
             "", _escape(parser.description or ""), "", ".. code-block:: text", ""]
    lines += ["   " + line for line in parser.format_usage().strip().splitlines()] + [""]
    for action in parser._actions:
        if action.option_strings and action.dest not in ("help",):
            lines += [f"``{_argument(action)}``", f"   {_escape(_help(action, prog))}", ""]
    for name, command in _subcommands(parser).items():
        heading = f"``{prog} {name}``"
        lines += [heading, "-" * len(heading), "", _escape(command.description or ""), "", ".. code-block:: text", ""]
        lines += ["   " + line for line in command.format_usage().strip().splitlines()] + [""]
        for action in command._actions:
            if action.dest == "help":
                continue
            lines += [f"``{_argument(action)}``", f"   {_escape(_help(action, command.prog)) or '(no help)'}", ""]
    return "\n".join(lines)


def campaign_reference() -> str:
    """The keys, tables, distributions and metrics of a campaign file, from the code that checks one."""
    from cosim_campaign.metrics import RUN_METRICS, WINDOW_METRICS
    from cosim_campaign.spec import CAMPAIGN_KEYS, DISTRIBUTIONS, SECTIONS
    from cosim.limits import MAX_RUNS

    lines = ["Generated from ``cosim_campaign.spec`` and ``cosim_campaign.metrics`` at every build.", "",
             "Tables", "------", ""]
    lines += [f"``[{name}]``\n   {_escape(text)}\n" for name, text in SECTIONS.items()]
    lines += ["Keys of ``[campaign]``", "----------------------", ""]
    lines += [f"``{name}``\n   {_escape(text)}\n" for name, text in CAMPAIGN_KEYS.items()]
    lines += ["Distributions", "-------------", "",
              "A ``[distributions]`` entry is ``{ kind = KIND, ... }`` with the arguments of its kind:", ""]
    lines += [f"``{kind}``\n   {', '.join(f'``{argument}``' for argument in arguments)}\n"
              for kind, arguments in DISTRIBUTIONS.items()]
    lines += ["Metrics", "-------", "", "Of the whole run (unit):", ""]
    lines += [f"- ``{name}`` ({unit})" for name, unit in RUN_METRICS.items()]
    lines += ["", "Over a window, asked for as ``NAME_START_STOP`` in seconds (``qbar_rms_200_500``):", ""]
    lines += [f"- ``{name}`` ({unit})" for name, unit in WINDOW_METRICS.items()]
    lines += ["", f"A campaign of more than {MAX_RUNS:,} runs is refused (``--max-runs``).", ""]
    return "\n".join(lines)


def variables() -> str:
    """The FMUs' variable tables, from each FMU class's ``VARIABLES``."""
    from cosim_build.variable_tables import rst_variable_tables

    return ("The FMUs' variables\n===================\n\nGenerated from each FMU class's ``VARIABLES`` at every "
            "build.\n\n" + rst_variable_tables())


def paper_rows() -> str:
    """Every quantity of the paper's tables and Figs. 9 and 10 beside the committed report's simulation."""
    from cosim_experiments import readme_rows

    records = json.loads((ROOT / "reports" / "paper_comparison.json").read_text(encoding="utf-8"))
    return list_table(readme_rows.rows(records))


def performance_rows() -> str:
    """The committed benchmark runs, ``bench/bench.json`` and, where it is committed, ``bench/bench_repeat.json``."""
    from cosim_tools import bench_readme

    runs = [json.loads((ROOT / "bench" / name).read_text(encoding="utf-8")) for name in bench_readme.RUNS
            if (ROOT / "bench" / name).exists()]
    return list_table(bench_readme.rows(runs))


def _report_page(page):
    return lambda: page(REPORT.read_text(encoding="utf-8"))


def _campaign_runs(name: str) -> int:
    from cosim_campaign.spec import load_campaign

    plan = load_campaign(ROOT / "examples" / name)
    return plan.runs * len(plan.points)


def substitutions() -> Dict[str, str]:
    """The numbers the docs' prose states, as ``|name|`` substitutions, from the code and files that define them."""
    import re as _re

    from cosim.limits import MAX_INFLATION, MAX_RUNS, MAX_STEPS, MAX_UNPACKED_BYTES
    from cosim.ssp import read_ssd
    from cosim_build.builder import FMU_SOURCES
    from cosim_campaign.spec import load_campaign
    from cosim_experiments.cases import DEFAULT_SEEDS, experiment_cases
    from cosim_experiments.records import TOLERANCE
    from plant_fmu.orbital_parameters import KITE_ALTITUDE, KITE_TETHER_LENGTH

    step = read_ssd(ROOT / "ssp" / "SystemStructure.ssd").experiment["step_size"]  # the laboratory's default
    requires = _re.search(r'requires-python = ">=([0-9.]+)"', (ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    return {"fmu_count": _WORDS[len(FMU_SOURCES)].capitalize(), "fmus": _WORDS[len(FMU_SOURCES)],
            "python": requires.group(1), "max_steps": f"{MAX_STEPS:,}", "max_runs": f"{MAX_RUNS:,}",
            "seeds": str(DEFAULT_SEEDS), "cases": str(len(experiment_cases())),
            "misalignment_runs": str(_campaign_runs("misalignment.toml")),
            "kite_runs": str(load_campaign(ROOT / "examples" / "kite_robustness.toml").runs),
            "tolerance": f"{TOLERANCE:.0%}".replace("%", " %"),
            "kite_tether": f"{KITE_TETHER_LENGTH / 1e3:g} km", "kite_altitude": f"{KITE_ALTITUDE / 1e3:g} km",
            "max_steps_time": f"{MAX_STEPS * step:,g} s", "max_unpacked": f"{MAX_UNPACKED_BYTES // 2 ** 20} MB",
            "max_inflation": str(MAX_INFLATION)}


def _cli() -> str:
    from cosim_cli.main import parser

    return cli_reference(parser())


#: The generated files, under ``docs/_generated/``, and what writes each.
PAGES = {"cli.rst": _cli, "campaign_keys.rst": campaign_reference, "variables.rst": variables,
         "paper_rows.rst": paper_rows, "findings.rst": _report_page(findings),
         "kite_tables.rst": _report_page(kite_tables), "performance_rows.rst": performance_rows}


def _write(app) -> None:
    generated = Path(app.srcdir) / "_generated"
    generated.mkdir(exist_ok=True)
    for name, page in PAGES.items():
        path = generated / name
        text = page()
        if not path.is_file() or path.read_text(encoding="utf-8") != text:  # unchanged files keep Sphinx's cache
            path.write_text(text, encoding="utf-8")


def setup(app):
    app.connect("builder-inited", _write)
    return {"parallel_read_safe": True}
