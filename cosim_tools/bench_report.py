"""``bench.md``: the benchmark's results as the tables the README quotes, with the issue's targets beside the ratios."""
from __future__ import annotations

from typing import Dict, List, Optional

from .bench_ab import LABORATORY
from .bench_peers import PEERS, REFERENCE, paired_ratio
from .bench_startup import INTERPRETER

__all__ = ["NOT_MEASURED", "markdown", "peer_ratio", "ranked", "targets", "verdict", "why_not_ranked"]

#: What a figure the benchmark files do not hold says (a file written before the benchmark measured it).
NOT_MEASURED = "not measured yet"


def _ms(seconds: float) -> str:
    return f"{seconds * 1e3:.0f}"


def ranked(peers: dict, key: str) -> bool:
    """Whether peer ``key``'s time may be set against ours: it ran, and its attitude was found to be ours.

    Ours with each algorithm are the references; Ecos's trajectory is
    checked apart (``ecos_check``), the others' in the first round
    (``trajectory``, bit for bit or to a clock's round-off): a peer not
    checked (a file written before the check) is not ranked either.
    """
    entry = peers.get(key, {})
    if "runs" not in entry:
        return False
    trajectory = entry.get("trajectory", {})
    return key == REFERENCE[key] or key.startswith("ecos") or trajectory.get("same", False) or \
        trajectory.get("round_off", False)


def peer_ratio(peers: dict, numerator: str, denominator: str, part: str = "runs") -> Optional[float]:
    """The paired ratio (:func:`paired_ratio`) of two peers' ``part`` (``runs``: whole, ``step_runs``: stepping).

    None when either did not run, has not this part, or is not :func:`ranked`.
    """
    first, second = peers.get(numerator, {}), peers.get(denominator, {})
    if not (ranked(peers, numerator) and ranked(peers, denominator) and part in first and part in second):
        return None
    return paired_ratio(first[part], second[part])


def why_not_ranked(entry: dict) -> str:
    """Why a peer that ran is not :func:`ranked`."""
    return "not ranked: its trajectory differs" if "trajectory" in entry else "not ranked: trajectory not checked"


def _process_ratio(results: dict, numerator: str, denominator: str) -> Optional[float]:
    process = results.get("process", {})
    if "runs" in process.get(numerator, {}) and "runs" in process.get(denominator, {}):
        return paired_ratio(process[numerator]["runs"], process[denominator]["runs"])
    return None


def targets(results: dict) -> List[Dict[str, object]]:
    """Each target of the issue: what was measured, the bound, whether it holds (None: not measured, or no bound).

    A row without a value says why in ``note``; a row with no bound is
    reported beside the others (``bound`` None).
    """
    rows = []
    peers = results["peers"]

    def add(what, value, bound=None, below=True, note=NOT_MEASURED):
        met = None if value is None or bound is None else (value <= bound if below else value >= bound)
        rows.append({"what": what, "value": value, "met": met, "note": note if value is None else "",
                     "bound": None if bound is None else f"{'≤' if below else '≥'} {bound:g}"})

    def not_ranked(key):
        return (why_not_ranked(peers[key]) if "runs" in peers.get(key, {}) and not ranked(peers, key)
                else NOT_MEASURED)

    add("our Gauss-Seidel run / the lean floor's, whole run", peer_ratio(peers, "master", "lean_floor"), 1.2)
    add("our Gauss-Seidel stepping / the lean floor's stepping",
        peer_ratio(peers, "master", "lean_floor", "step_runs"), 1.2)
    add("our Gauss-Seidel run recording the attitude alone, as the floor does / the lean floor's, whole run",
        peer_ratio(peers, "master_attitude", "lean_floor"))
    add("our Jacobi run / Ecos's (Jacobi), one core, whole run", peer_ratio(peers, "master_jacobi", "ecos_one_core"),
        0.8)
    add("our Jacobi stepping / Ecos's stepping, one core",
        peer_ratio(peers, "master_jacobi", "ecos_one_core", "step_runs"))
    ab = results.get("fmus_ab", {}).get("systems", {}).get(LABORATORY)
    add(f"stepping of our FMUs / of {results['fmus_ab']['revision']}'s, the same master (A/B)" if ab
        else "stepping of our FMUs / of a baseline's, the same master (A/B)",
        ab["step_ratio"] if ab else None, 0.65, note=f"{NOT_MEASURED} (bench --baseline REV)")
    add("our Jacobi run / libcosim's (Jacobi)", peer_ratio(peers, "master_jacobi", "libcosim"), 1.0,
        note=not_ranked("libcosim"))
    add("our run / fmpy simulate_ssp's", peer_ratio(peers, "master", "fmpy_simulate_ssp"), 1.0,
        note=not_ranked("fmpy_simulate_ssp"))
    add("`tethered-pointing run --no-plot` in a checkout / `tethered-pointing run SSP --no-plot`, processes",
        _process_ratio(results, "cosim_run_checkout", "cosim_run_no_plot"), 1.3)
    process = results.get("process", {}).get("cosim_run_no_plot")
    add("`tethered-pointing run SSP --no-plot` process / our in-process run",
        None if process is None else process["median"] / peers["master"]["median"], 2.0)
    workers = results["throughput"]["by_workers"]
    add("runs/s of one worker × one run's stepping time", workers["1"]["per_worker_over_stepping_rate"], 0.85,
        below=False)
    if "2" in workers:
        add("runs/s of 2 workers / of 1", results["throughput"]["speedup"]["2"], 1.8, below=False)
    if "reproduce_seconds_by_jobs" in results:
        add("`tethered-pointing reproduce` on 2 workers [s]", results["reproduce_seconds_by_jobs"].get("2"), 60.0)
    return rows


def verdict(met: List[Optional[bool]], names: List[str], bound: Optional[str]) -> str:
    """One target's verdict over several benchmark runs (``met`` of each, named ``names``)."""
    if bound is None:
        return "no target"
    measured = [(name, ok) for name, ok in zip(names, met) if ok is not None]
    if not measured:
        return f"{bound}: {NOT_MEASURED}"
    if all(ok for _, ok in measured):
        return f"{bound}: met" + ("" if len(measured) == len(met) else " in " + " and ".join(
            f"`{name}`" for name, _ in measured))
    if not any(ok for _, ok in measured):
        return f"{bound}: **not met**"
    return f"{bound}: met in " + " and ".join(f"`{name}`" for name, ok in measured if ok)


def _cell(seconds: Optional[float]) -> str:
    return "" if seconds is None else f"{seconds:.3f}"


def _row(*cells) -> str:
    """One row of a Markdown table."""
    return "| " + " | ".join(str(cell) for cell in cells) + " |"


def _peers(results: dict) -> List[str]:
    peers = results["peers"]
    lines = ["| on the same .ssp, one core | runs | whole [s] (spread) | setup [s] | stepping [s] | after [s] | "
             "whole / ours | stepping / ours | trajectory |", "|---|---|---|---|---|---|---|---|---|"]
    for key, label in PEERS.items():
        if key not in peers:
            continue
        entry = peers[key]
        if "skipped" in entry:
            lines.append(f"| {label} | did not run: {entry['skipped']} | | | | | | | |")
            continue
        reference = REFERENCE[key]
        if key == reference:
            compared, whole, stepping = "ours", "1.00", "1.00"
        elif not ranked(peers, key):
            compared = "**differs**" if "trajectory" in entry else "not checked"
            whole = stepping = "not ranked"
        else:
            trajectory = entry.get("trajectory", {})
            compared = ("see the check below" if key.startswith("ecos") else "ours bit for bit"
                        if trajectory.get("same") else
                        f"ours to round-off (at most {trajectory['max_difference']:.3g} rad apart)")
            whole, stepping = (f"{value:.2f}" if value is not None else "" for value in (
                peer_ratio(peers, key, reference), peer_ratio(peers, key, reference, "step_runs")))
        trajectory = entry.get("trajectory")
        if trajectory is not None and not ranked(peers, key):
            compared += (f": `vehicle.attitude` {trajectory['at_stop']!r} rad at {results['stop_time']:g} s, "
                         f"ours {trajectory['ours_at_stop']!r}"
                         + (f" (at most {trajectory['max_difference']:.3g} rad apart)"
                            if "max_difference" in trajectory else ""))
        lines.append(_row(label, entry.get("repetitions", len(entry["runs"])),
                          f"{entry['median']:.3f} ({entry['min']:.3f}–{entry['max']:.3f})",
                          *(_cell(entry.get(part)) for part in ("load_init", "step", "terminate")),
                          whole, stepping, compared))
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
    ssp, checkout = process["cosim_run_no_plot"], process.get("cosim_run_checkout", {"skipped": NOT_MEASURED})
    lines = [f"Whole processes ({results['stop_time']:g} s, {process['csv_rows']} CSV rows, start to exit, "
             f"runs of each: {len(ssp['runs'])}, alternating): `tethered-pointing run SSP --no-plot` {ssp['median']:.3f} s "
             f"(spread {ssp['min']:.3f}–{ssp['max']:.3f}); "
             + (f"`tethered-pointing run --no-plot` in this checkout, the README's Quick start, its build current: "
                f"{checkout['median']:.3f} s ({checkout['min']:.3f}–{checkout['max']:.3f}); "
                if "runs" in checkout else f"`tethered-pointing run --no-plot` in a checkout: not measured ({checkout['skipped']}); ")
             + f"`python -c pass`: {process['python_c_pass']['median']:.3f} s.", ""]
    costs = results["startup"]
    columns = {"usual": "`tethered-pointing run SSP`", "first_run_on_the_machine": "`tethered-pointing run SSP`, first run on a machine",
               "readme_command": "`tethered-pointing run` in a checkout (the README's)"}
    columns = {key: label for key, label in columns.items() if key in costs}
    lines += ["Where one `tethered-pointing run … --no-plot` process goes: the parts of the run whose whole process is the median "
              "of its repetitions (one run, so that they add up to its whole) [ms]:", "",
              "| part | " + " | ".join(columns.values()) + " |", "|---" * (len(columns) + 1) + "|"]
    labels = [label for label in dict.fromkeys(part for key in columns for part in costs[key]) if label != INTERPRETER]
    for label in [*labels, INTERPRETER]:
        lines.append(f"| {label} | " + " | ".join(_ms(costs[key][label]) if label in costs[key] else "—"
                                                   for key in columns) + " |")
    lines.append("| the whole process | " + " | ".join(_ms(sum(costs[key].values())) for key in columns) + " |")
    csv = results["csv"]
    lines += ["", f"Streaming the CSV costs {_ms(csv['with']['median'] - csv['without']['median'])} ms of a run "
              f"({csv['with']['median']:.3f} s with it, {csv['without']['median']:.3f} s without, in-process, "
              f"runs of each: {len(csv['with']['runs'])}; a difference of medians)."]
    return lines


def _fmus_ab(ab: dict) -> List[str]:
    lines = [f"Our FMUs (B) against those built from `{ab['revision']}` (A), the same master, the same system and "
             "parameters, interleaved ABBA in one process on one core after one untimed round; both trajectories "
             "bit for bit the same. A ratio is the median of B/A within each pair:", "",
             "| system | pairs | A stepping [s] | B stepping [s] | B/A stepping (quartiles; range) | B/A whole run | "
             "B/A whole run's CPU time |", "|---|---|---|---|---|---|---|"]
    for name, row in ab["systems"].items():
        first, _, third = row["step_ratio_quartiles"]
        low, high = row["step_ratio_range"]
        lines.append(_row(f"{name} ({row['parameter_set'] or 'its default set'})", row["repetitions"],
                          f"{row['step_A_median']:.3f}", f"{row['step_B_median']:.3f}",
                          f"{row['step_ratio']:.3f} ({first:.3f}–{third:.3f}; {low:.3f}–{high:.3f})",
                          f"{row['whole_ratio']:.3f}", f"{row['cpu_ratio']:.3f}"))
    return lines


def _throughput(results: dict) -> List[str]:
    throughput = results["throughput"]
    lines = [f"Campaign throughput ({throughput['runs']} runs of {throughput['stop_time']:g} s, local workers, "
             f"medians over alternating rounds: {throughput['rounds']}). In the benchmark's process: `run_campaign`, "
             "worker start-up included; the whole command: `tethered-pointing campaign FILE --workers N` as a process (its "
             "interpreter, imports, fork server, table and plots). One run's stepping alone, the mean of the "
             f"stepping loops of its runs as timed in the workers: {throughput['stepping_seconds']:.3f} s, so "
             f"{1 / throughput['stepping_seconds']:.2f} runs/s at most per worker. The last column is computed, not "
             "measured: the workers' count times their share of time stepping over one worker's share, what the pool "
             "would give were the host's speed the same in both campaigns of a round:", "",
             "| workers | runs/s in-process | runs/s, the whole command | stepping of one of its runs [s] | "
             "per worker × stepping time | speed-up | same table | computed: speed-up at equal stepping speed |",
             "|---|---|---|---|---|---|---|---|"]
    one = throughput["by_workers"][min(throughput["by_workers"], key=int)]["per_worker_over_stepping_rate"]
    for count, row in throughput["by_workers"].items():
        command = f"{row['command_runs_per_second']:.2f}" if "command_runs_per_second" in row else NOT_MEASURED
        lines.append(_row(count, f"{row['runs_per_second']:.2f}", command, f"{row['stepping_seconds']:.3f}",
                          f"{row['per_worker_over_stepping_rate']:.2f}", f"{throughput['speedup'][count]:.2f}",
                          "yes" if row["same_table"] else "NO",
                          f"{int(count) * row['per_worker_over_stepping_rate'] / one:.2f}"))
    return lines


def _scaling(results: dict) -> List[str]:
    scaling = results["scaling"]
    lines = ["", f"Scaling (medians, repetitions of each point: {scaling['repetitions']}; ours (Gauss-Seidel) and Ecos "
             "(Jacobi), one core, whole runs):"]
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
             f"{results['stop_time']:g} s of fine pointing at {results['step_size']} s; the comparisons pinned to "
             f"CPU {results['cpu']}. Each row gives the repetitions it ran (runs), alternating with the others, "
             "after one untimed round; a figure is their median; a ratio is the median of the ratios within each "
             "repetition, against ours with the same algorithm (Gauss-Seidel, or Jacobi for Ecos and libcosim). "
             "Setup: loading and initialization; stepping: the stepping loop alone; after: the rest of the whole "
             "(termination, results). A peer whose attitude is not ours bit for bit is not ranked.", "",
             "The floor is the four laboratory models (plant_fmu's stepper, vehicle and autocollimator, the "
             "controller) called directly in a plain Python loop, in the Gauss-Seidel order the SSD runs them, "
             "recording the attitude alone into a preallocated array "
             "(`cosim_experiments.monolithic.lean_attitude`): the models' own work and little else, its attitude "
             "ours bit for bit; its setup is the models' construction with the controller's design.", ""]
    lines += _peers(results)
    lines += ["", "| target | measured | bound | met |", "|---|---|---|---|"]
    for row in targets(results):
        value = row["note"] if row["value"] is None else f"{row['value']:.2f}"
        met = "—" if row["met"] is None else ("yes" if row["met"] else "**no**")
        lines.append(f"| {row['what']} | {value} | {row['bound'] or 'no target'} | {met} |")
    if "fmus_ab" in results:
        lines += [""] + _fmus_ab(results["fmus_ab"])
    lines += [""] + _ecos_check(results["ecos_check"]) + [""] + _startup(results)
    lines += [""] + _throughput(results)
    lines += _scaling(results)
    accuracy = results["accuracy"]
    lines += ["", f"Accuracy of the {accuracy['step_size']} s step (no sensor noise, against the monolithic "
              f"reference at {accuracy['reference_step']} s): max {accuracy['max_attitude_difference_arcsec']:.3g} "
              f"arcsec, rms {accuracy['rms_attitude_difference_arcsec']:.3g} arcsec."]
    boundary = results["boundary"]
    lines += ["", f"The FMI boundary from a C host, median ns per call of {boundary['calls']} (a model that does "
              "nothing, eight values per get and set):", "",
              "| native layer | fmi2SetReal / fmi3SetFloat64 (8) | fmi2GetReal / fmi3GetFloat64 (8) | "
              "fmi2DoStep / fmi3DoStep |", "|---|---|---|---|"]
    fmi2 = ("set_real_8_ns", "get_real_8_ns", "do_step_ns")
    fmi3 = ("set_float64_8_ns", "get_float64_8_ns", "do_step_ns")
    for key, label, columns in (("ours", "this project's, FMI 2.0 (fmu_runtime/fmi2_python.c)", fmi2),
                                ("ours_fmi3", "this project's, FMI 3.0 (fmu_runtime/fmi3_python.c)", fmi3),
                                ("pythonfmu", "pythonfmu 0.7's, FMI 2.0", fmi2)):
        row = boundary[key]
        cells = ([f"{row[k]:.0f}" for k in columns] if "error" not in row
                 else [f"did not run: {' '.join(row['error'])}", "", ""])
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    if "reproduce_seconds_by_jobs" in results:
        lines += ["", "| `tethered-pointing reproduce` worker processes (one run each) | wall [s] |", "|---|---|"]
        lines += [f"| {jobs} | {seconds:.1f} |" for jobs, seconds in results["reproduce_seconds_by_jobs"].items()]
    if "soak" in results:
        soak = results["soak"]
        lines += ["", f"Soak: {soak['hours']:g} h simulated in {soak['wall_time']:.0f} s; resident memory "
                  f"{soak['rss_first_mb']:.1f} MB after the first hour, {soak['rss_last_mb']:.1f} MB at the end; "
                  f"{soak['missed_samples']} missed controller samples; attitude at most "
                  f"{soak['attitude_max_arcsec']:.2f} arcsec (rms {soak['attitude_rms_arcsec_last']:.2f} in the last hour)."]
    if "benchmark_seconds_by_part" in results:
        parts = results["benchmark_seconds_by_part"]
        lines += ["", f"The benchmark took {sum(parts.values()):.0f} s: "
                  + ", ".join(f"{part} {seconds:.0f} s" for part, seconds in parts.items()) + "."]
    return "\n".join(lines) + "\n"
