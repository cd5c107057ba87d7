"""``bench.md``: the benchmark's results as the tables the README quotes, with the issue's targets beside the ratios."""
from __future__ import annotations

from typing import Dict, List, Optional

from .bench_peers import PEERS, paired_ratio

__all__ = ["markdown", "targets"]


def _ms(seconds: float) -> str:
    return f"{seconds * 1e3:.0f}"


def _ratio(results: dict, numerator: str, denominator: str) -> Optional[float]:
    peers = results["peers"]
    if "runs" in peers.get(numerator, {}) and "runs" in peers.get(denominator, {}):
        return paired_ratio(peers[numerator]["runs"], peers[denominator]["runs"])
    return None


def targets(results: dict) -> List[Dict[str, object]]:
    """Each target of the issue: what was measured, the bound, and whether it holds (None: not measured)."""
    rows = []

    def add(what, value, bound, below=True):
        met = None if value is None else (value <= bound if below else value >= bound)
        rows.append({"what": what, "value": value, "bound": f"{'≤' if below else '≥'} {bound:g}", "met": met})

    add("our whole run / Ecos's whole run, one core", _ratio(results, "master", "ecos_one_core"), 0.8)
    add("our whole run / the monolithic floor", _ratio(results, "master", "monolithic"), 2.0)
    add("our whole run / libcosim's", _ratio(results, "master", "libcosim"), 1.0)
    add("our whole run / simulate_ssp's", _ratio(results, "master", "fmpy_simulate_ssp"), 1.0)
    process = results["process"]["cosim_run_no_plot"]["median"]
    add("`cosim run --no-plot` process / our whole run", process / results["peers"]["master"]["median"], 1.5)
    workers = results["throughput"]["by_workers"]
    add("runs/s of one worker × one run's stepping time", workers["1"]["per_worker_over_stepping_rate"], 0.85,
        below=False)
    if "2" in workers:
        add("runs/s of 2 workers / of 1", results["throughput"]["speedup"]["2"], 1.8, below=False)
    if "reproduce_seconds_by_jobs" in results:
        add("`cosim reproduce` on 2 workers [s]", results["reproduce_seconds_by_jobs"].get("2"), 60.0)
    return rows


def _peers(results: dict) -> List[str]:
    peers = results["peers"]
    lines = ["| on the same .ssp, one core | median [s] | spread over runs [s] | ratio to ours | stepping alone [s] |",
             "|---|---|---|---|---|"]
    for key, label in PEERS.items():
        if key not in peers:
            continue
        entry = peers[key]
        if "skipped" in entry:
            lines.append(f"| {label} | did not run: {entry['skipped']} | | | |")
            continue
        step = f"{entry['step']:.3f}" if "step" in entry else ""
        lines.append(f"| {label} | {entry['median']:.3f} | {entry['min']:.3f}–{entry['max']:.3f} "
                     f"({len(entry['runs'])} runs) | {_ratio(results, key, 'master'):.2f} | {step} |")
    return lines


def _ecos_check(check: dict) -> List[str]:
    if "skipped" in check:
        return [f"Ecos's trajectory: not checked: {check['skipped']}."]
    attitude = check["attitude_at_stop"]
    lines = [f"Ecos against our Jacobi master, {check['outputs']} Real outputs at each of {check['steps']} steps "
             f"({check['stop_time']:g} s): `vehicle.attitude` at {check['stop_time']:g} s is "
             f"{attitude['ecos']!r} rad in Ecos and {attitude['ours']!r} rad in ours."]
    differing = check["differing_steps"]
    if not differing:
        lines.append("Every output agrees bit for bit.")
        return lines
    misread = "; ".join(f"`{name}` = {values['ssv']!r} in the .ssv, {values['ecos']!r} in Ecos"
                        for name, values in check["misread_parameters"].items())
    lines.append(f"They differ in the last bits at some steps of {', '.join(sorted(differing))}: Ecos reads "
                 f"{misread or 'no parameter differently'}.")
    again = check["differing_steps_with_ecos_parameters"]
    lines.append("Given Ecos's value, ours agrees with Ecos bit for bit on every output at every step."
                 if not again else f"Given Ecos's values, still different: {', '.join(sorted(again))}.")
    return lines


def _startup(results: dict) -> List[str]:
    process = results["process"]
    usual, first = results["startup"]["usual"], results["startup"]["first_run_on_the_machine"]
    lines = [f"`cosim run --no-plot` ({results['stop_time']:g} s, {process['csv_rows']} CSV rows), process start to "
             f"exit: {process['cosim_run_no_plot']['median']:.3f} s (spread "
             f"{process['cosim_run_no_plot']['min']:.3f}–{process['cosim_run_no_plot']['max']:.3f}); "
             f"`python -c pass`: {process['python_c_pass']['median']:.3f} s.", "",
             "| part of one `cosim run --no-plot` process [ms] | usual | first run on a machine |", "|---|---|---|"]
    for label in dict.fromkeys([*usual, *first]):
        lines.append(f"| {label} | {_ms(usual[label]) if label in usual else '—'} | "
                     f"{_ms(first[label]) if label in first else '—'} |")
    rest = process["cosim_run_no_plot"]["median"] - sum(usual.values())
    lines.append(f"| the interpreter's start and exit, the command line (the whole process less the above) | "
                 f"{_ms(rest)} | |")
    csv = results["csv"]
    lines += ["", f"Streaming the CSV costs {_ms(csv['with']['median'] - csv['without']['median'])} ms of a run "
              f"({csv['with']['median']:.3f} s with it, {csv['without']['median']:.3f} s without, in-process)."]
    return lines


def _scaling(results: dict) -> List[str]:
    scaling = results["scaling"]
    lines = []
    for series, unit, what in (("duration", "simulated s", "simulated duration [s]"),
                               ("loops", "loop", f"control loops ({results['stop_time']:g} s)")):
        values = scaling[f"seconds_by_{series}"]
        who = list(values)
        lines += ["", f"| {what} | " + " | ".join(f"{w} [s]" for w in who) + " |", "|---" * (len(who) + 1) + "|"]
        for point in values["ours"]:
            lines.append(f"| {point} | " + " | ".join(f"{values[w][point]:.3f}" for w in who) + " |")
        fits = scaling[f"fit_by_{series}"]
        lines.append("")
        lines += [f"- {w}: {fits[w]['fixed']:.3f} s + {fits[w]['slope'] * 1e3:.3f} ms per {unit} "
                  f"(largest residual {fits[w]['max_relative_residual'] * 100:.0f} %)" for w in who]
    if "ecos_skipped" in scaling:
        lines.append(f"- Ecos: did not run: {scaling['ecos_skipped']}")
    return lines


def markdown(results: dict) -> str:
    machine = results["machine"]
    load = ", ".join(f"{value:.2f}" for value in machine["load_average_at_start"])
    lines = [f"Benchmark on {machine['cpu']}, {machine['cores']} cores, {machine['memory_gib']} GiB, "
             f"{machine['system']}, {machine['python']}; compiled loop: {machine['compiled_loop']}. "
             f"Load average {load} at the start, "
             f"{', '.join(f'{v:.2f}' for v in machine['load_average_at_end'])} at the end. "
             f"Median of {results['repetitions']} repetitions (libcosim, simulate_ssp and Ecos's default pool: "
             f"at most 3), alternating, after one untimed round; {results['stop_time']:g} s of fine pointing at "
             f"{results['step_size']} s; the comparisons pinned to CPU {results['cpu']}. A ratio is the median "
             "of the ratios within each repetition.", ""]
    lines += _peers(results)
    lines += ["", "| target | measured | bound | met |", "|---|---|---|---|"]
    for row in targets(results):
        value = "not measured" if row["value"] is None else f"{row['value']:.2f}"
        met = "—" if row["met"] is None else ("yes" if row["met"] else "**no**")
        lines.append(f"| {row['what']} | {value} | {row['bound']} | {met} |")
    lines += [""] + _ecos_check(results["ecos_check"]) + [""] + _startup(results)
    throughput = results["throughput"]
    lines += ["", f"Campaign throughput ({throughput['runs']} runs of {throughput['stop_time']:g} s, local workers, "
              f"start-up included, medians of {throughput['rounds']} alternating rounds; one run's stepping alone, "
              f"the mean of the stepping loops of its runs as timed in the workers: "
              f"{throughput['stepping_seconds']:.3f} s, so {1 / throughput['stepping_seconds']:.2f} runs/s at most "
              "per worker). The speed-up at equal stepping speed is the workers' count times their share of time "
              "stepping over one worker's: what the pool gives, whatever the host's speed did between rounds:", "",
              "| workers | runs/s | stepping of one of its runs [s] | per worker × stepping time | speed-up | "
              "at equal stepping speed | same table |", "|---|---|---|---|---|---|---|"]
    one = throughput["by_workers"][min(throughput["by_workers"], key=int)]["per_worker_over_stepping_rate"]
    for count, row in throughput["by_workers"].items():
        lines.append(f"| {count} | {row['runs_per_second']:.2f} | {row['stepping_seconds']:.3f} | "
                     f"{row['per_worker_over_stepping_rate']:.2f} | {throughput['speedup'][count]:.2f} | "
                     f"{int(count) * row['per_worker_over_stepping_rate'] / one:.2f} | "
                     f"{'yes' if row['same_table'] else 'NO'} |")
    lines += _scaling(results)
    accuracy = results["accuracy"]
    lines += ["", f"Accuracy of the {accuracy['step_size']} s step (no sensor noise, against the monolithic "
              f"reference at {accuracy['reference_step']} s): max {accuracy['max_attitude_difference_arcsec']:.3g} "
              f"arcsec, rms {accuracy['rms_attitude_difference_arcsec']:.3g} arcsec."]
    boundary = results["boundary"]
    lines += ["", f"The FMI boundary from a C host, median ns per call of {boundary['calls']} (a model that does "
              "nothing, eight values per get and set):", "",
              "| native layer | fmi2SetReal (8) | fmi2GetReal (8) | fmi2DoStep |", "|---|---|---|---|"]
    for key, label in (("ours", "this project's (fmu_runtime/fmi2_python.c)"), ("pythonfmu", "pythonfmu 0.7's")):
        row = boundary[key]
        cells = ([f"{row[k]:.0f}" for k in ("set_real_8_ns", "get_real_8_ns", "do_step_ns")] if "error" not in row
                 else [f"did not run: {' '.join(row['error'])}", "", ""])
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    if "reproduce_seconds_by_jobs" in results:
        lines += ["", "| `cosim reproduce` worker processes | wall [s] |", "|---|---|"]
        lines += [f"| {jobs} | {seconds:.1f} |" for jobs, seconds in results["reproduce_seconds_by_jobs"].items()]
    if "soak" in results:
        soak = results["soak"]
        lines += ["", f"Soak: {soak['hours']:g} h simulated in {soak['wall_time']:.0f} s; resident memory "
                  f"{soak['rss_first_mb']:.1f} MB after the first hour, {soak['rss_last_mb']:.1f} MB at the end; "
                  f"{soak['missed_samples']} missed controller samples; attitude at most "
                  f"{soak['attitude_max_arcsec']:.2f} arcsec (rms {soak['attitude_rms_arcsec_last']:.2f} in the last hour)."]
    return "\n".join(lines) + "\n"
