"""Hardening (issue 13): the bad inputs and faults that got through, each refused in one line or made safe.

Every refusal is driven through the command line, in this process (``cli.main``):
one line on stderr, no traceback, exit status 2, and no file anywhere but in
the output folder.  The cases and their tests are listed in tests/README.md.
"""
import io
import json
import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest

import cosim_campaign as campaign
from cosim import checkpoint, interruption, limits, outputs, scratch, ssp
from cosim.errors import CosimError, CosimWarning, Interrupted
from cosim.instance import LogRecord
from cosim.recorder import partial_path
from cosim.simulation import simulate
from cosim_cli import batch, main as cli
from test_reliability import _fmu_with, _members, _replace, _ssp_with, _write_zip

ROOT = Path(__file__).resolve().parents[1]


def _tree(folder: Path):
    return {p.relative_to(folder) for p in folder.rglob("*")} if folder.exists() else set()


def _scratch_entries():
    """What this process's temporary folder holds besides its extracted FMUs (kept for the session)."""
    folder = scratch.process_folder()
    return {p.name for p in folder.iterdir()} - {"fmu", ".lock"}


def _cli(capsys, arguments, message, status=2, out=None):
    """``cosim ARGUMENTS`` answers ``cosim: error: ...MESSAGE...`` in one line with ``status``, writing
    nothing outside ``out`` (the test's folder minus the output folder, and the temporary folder)."""
    here = Path(os.getcwd())
    before, temporary = _tree(here), _scratch_entries()
    code = cli.main([str(a) for a in arguments])
    captured = capsys.readouterr()
    assert code == status, captured.err
    assert captured.err.startswith("cosim: error: ") and captured.err.count("\n") == 1, captured.err
    assert "Traceback" not in captured.err + captured.out
    assert message in captured.err, captured.err
    appeared = {path for path in _tree(here) - before if out is None or not (here / path).is_relative_to(out)}
    assert not appeared, appeared
    assert _scratch_entries() <= temporary
    return captured.err


@pytest.fixture
def here(tmp_path, monkeypatch):
    """The test's own working folder: the user's files live here, outputs go to ``out``."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _run(ssp_path, *options, out="out"):
    return [str(a) for a in ("run", ssp_path, "--stop-time", "2", "--no-plot", "--out", out, *options)]


# numbers


def _ssv_seed(ssp_path, tmp_path, value):
    members = _members(ssp_path)
    members["resources/fine_pointing.ssv"] = members["resources/fine_pointing.ssv"].replace(
        b'<ssv:Parameter name="sensor.seed"><ssv:Integer value="1"/>',
        f'<ssv:Parameter name="sensor.seed"><ssv:Integer value="{value}"/>'.encode())
    return _write_zip(tmp_path / "seeded.ssp", members)


@pytest.mark.parametrize("options, message", [
    (["--set", "sensor.seed=4294967297"],
     "tethered_pointing.ssp: --set sensor.seed: 4294967297 is outside the range of an FMI Integer "
     "(-2147483648 to 2147483647); it would wrap to 1"),
    (["--set", "sensor.seed=-2147483649"], "-2147483649 is outside the range of an FMI Integer"),
    (["--set", "vehicle.mass=5_0"], "--set vehicle.mass: '5_0' is not a number"),
    (["--set", "sensor.seed=1_0"], "'1_0' is not an integer"),
    (["--stop-time", "inf"], "argument --stop-time: 'inf' is not a finite number"),
    (["--stop-time", "1e300"], "is 2e+301 communication steps, more than the limit of 2000000"),
    (["--step", "inf"], "argument --step: 'inf' is not a finite number"),
    (["--step", "1e-7"], "2.0 s in steps of 1e-07 s is 2e+07 communication steps, more than the limit"),
    (["--checkpoint-every", "nan"], "argument --checkpoint-every: 'nan' is not a finite number"),
    (["--component-step", "controller=inf"], "--component-step 'controller=inf': expected component=seconds"),
    (["--output-interval", "0.07"], "output interval 0.07 s is not a whole number of communication steps of 0.05 s"),
    (["--set", "vehicle.max_step=1e-9"], "vehicle: doStep failed at t = 0.0 s: max_step 1e-09 s would split the "
                                         "0.05 s step into 50000000 RK4 substeps, more than 1000"),
])
def test_numbers_that_are_not_finite_or_not_in_range_are_refused_with_the_users_value(ssp_path, here, capsys,
                                                                                     options, message):
    _cli(capsys, _run(ssp_path, *options), message, out=here / "out")


@pytest.mark.parametrize("options, message", [
    (["--params", "nothere"], "cosim: error: tethered_pointing.ssp: no parameter set 'nothere' in the SSP (known: "
                              "fine_pointing, lag_model_table, no_cm_estimation, realistic_misalignment)"),
    (["--params", "fine_pointng"], "no parameter set 'fine_pointng' in the SSP (did you mean 'fine_pointing'?)"),
    (["--set", "vehicle.mas=5"], "tethered_pointing.ssp: --set: parameter 'vehicle.mas': 'vehicle' has no variable "
                                 "'mas' (did you mean 'mass'?)"),
    (["--set", "vehicl.mass=5"], "names unknown component 'vehicl' (did you mean 'vehicle'?)"),
    (["--output-variables", "vehicle.atitude"], "output variable 'vehicle.atitude' is not an output of the system "
                                                "(did you mean 'vehicle.attitude'"),
    (["--component-step", "controler=0.5"], "--component-step names unknown component 'controler' (did you mean "
                                            "'controller'?)"),
])
def test_misspelt_names_get_the_closest_valid_ones_and_the_users_file(ssp_path, here, capsys, options, message):
    _cli(capsys, _run(ssp_path, *options), message, out=here / "out")


def test_an_integer_beyond_32_bits_in_an_ssv_is_refused_not_wrapped(ssp_path, here, capsys):
    _cli(capsys, _run(_ssv_seed(ssp_path, here, 4294967297)),
         "fine_pointing.ssv: parameter 'sensor.seed': 4294967297 is outside the range of an FMI Integer",
         out=here / "out")


def test_the_api_refuses_the_same_numbers(ssp_path):
    for options, message in [(dict(stop_time=math.inf), "stop time must be finite"),
                             (dict(step_size=math.nan), "communication step must be positive and finite"),
                             (dict(stop_time=1e300), "more than the limit of 2000000"),
                             (dict(stop_time=2, max_steps=10), "more than the limit of 10"),
                             (dict(checkpoint_every=math.nan), "checkpoint interval must be a positive, finite"),
                             (dict(component_steps={"controller": math.inf}), "step of component 'controller'"),
                             (dict(parameters={"sensor.seed": 4294967297}), "it would wrap to 1")]:
        with pytest.raises(CosimError, match=re.escape(message)):
            simulate(ssp_path, **{"stop_time": 2, **options})


# output paths, checked before the run


@pytest.mark.parametrize("case, message", [
    ("out is a file", "--out afile: not a folder"),
    ("out under a file", "--out afile/sub: afile is a file"),
    ("result is a folder", "--out out/fine_pointing.csv: a folder, not a file"),
    ("partial is a folder", "--out out/fine_pointing.csv.partial: a folder, not a file"),
    ("checkpoint under a file", "--checkpoint afile/run.ckpt: afile is a file"),
    ("checkpoint is a folder", "--checkpoint out: a folder, not a file"),
])
def test_output_paths_are_checked_before_the_run_starts(ssp_path, here, capsys, monkeypatch, case, message):
    (here / "afile").write_text("mine\n")
    options = {"out is a file": ["--out", "afile"], "out under a file": ["--out", "afile/sub"],
               "checkpoint under a file": ["--checkpoint", "afile/run.ckpt"], "checkpoint is a folder":
               ["--checkpoint", "out"]}.get(case, [])
    (here / "out").mkdir()
    if case == "result is a folder":
        (here / "out" / "fine_pointing.csv").mkdir()
    if case == "partial is a folder":
        (here / "out" / "fine_pointing.csv.partial").mkdir()
    started = []
    monkeypatch.setattr(ssp, "load", lambda *a, **k: started.append(a))  # the run must not even start
    _cli(capsys, ["run", ssp_path, "--stop-time", "2", "--no-plot", "--out", "out", *options], message)
    assert not started
    assert (here / "afile").read_text() == "mine\n"


def test_a_checkpoint_that_cannot_be_written_leaves_no_temporary_file(tmp_path):
    (tmp_path / "run.ckpt").mkdir()
    with pytest.raises(CosimError, match="cannot write the checkpoint"):
        checkpoint.save(tmp_path / "run.ckpt", checkpoint.Checkpoint({}, 0, {}, [np.zeros(1, np.int64)]))
    assert _tree(tmp_path) == {Path("run.ckpt")}


# FMUs and archives


def _not_a_library(data):
    members = _members(io.BytesIO(data))
    members["binaries/linux64/Autocollimator.so"] = b"this is not an ELF file\n" * 100
    buffer = io.BytesIO()
    _write_zip(buffer, members)
    return _fmu_with(buffer.getvalue())  # the GUID made to match: the library itself is what is wrong


def _internal_dtd(text):
    return text.replace("<fmiModelDescription", '<!DOCTYPE fmiModelDescription [<!ENTITY e "x">]>'
                                                "<fmiModelDescription", 1)


def _bad_central_directory(path):
    data = bytearray(path.read_bytes())
    end = data.rfind(b"PK\x05\x06")
    size = int.from_bytes(data[end + 12:end + 16], "little")
    data[end + 12:end + 16] = (size + 1).to_bytes(4, "little")
    path.write_bytes(bytes(data))
    return path


@pytest.mark.parametrize("case, message", [
    ("binary not a shared library", "sensor: binaries/linux64/Autocollimator.so cannot be loaded as a shared "
                                    "library (invalid ELF header)"),
    ("internal DTD", "Autocollimator.fmu: modelDescription.xml: XML with a DOCTYPE or entities is refused"),
    ("wrong central-directory size", "case.ssp: unreadable archive (Bad magic number for central directory)"),
])
def test_broken_fmus_and_archives_are_one_line(ssp_path, here, capsys, case, message):
    if case == "binary not a shared library":
        path = _ssp_with(ssp_path, here, fmus={"Autocollimator": _not_a_library})
    elif case == "internal DTD":
        path = _ssp_with(ssp_path, here, fmus={"Autocollimator": lambda data: _fmu_with(data, _internal_dtd)})
    else:
        path = _bad_central_directory(_ssp_with(ssp_path, here))
    _cli(capsys, _run(path), message, out=here / "out")
    assert Path(os.getcwd()) == here  # fmpy changes into the library's folder and does not come back


def test_a_nested_fmu_bomb_is_refused_before_any_member_is_read(ssp_path, here, capsys, monkeypatch):
    def bomb(data):  # 32 MB of zeros that deflate to 32 kB, inside the FMU inside the .ssp
        members = _members(io.BytesIO(data))
        members["resources/zeros.bin"] = bytes(32 * 1024 * 1024)
        buffer = io.BytesIO()
        _write_zip(buffer, members)
        return _fmu_with(buffer.getvalue())

    path = _ssp_with(ssp_path, here, fmus={"Autocollimator": bomb})
    assert path.stat().st_size < 2 * 1024 * 1024
    monkeypatch.setattr(limits, "MAX_UNPACKED_BYTES", 24 * 1024 * 1024)  # the limit scaled down with the bomb
    opened = []
    original = zipfile.ZipFile.open
    monkeypatch.setattr(zipfile.ZipFile, "open", lambda self, name, *a, **k: opened.append(
        getattr(name, "filename", name)) or original(self, name, *a, **k))
    _cli(capsys, _run(path), "Autocollimator.fmu: unpacks to 3", out=here / "out")
    assert "resources/zeros.bin" not in opened


def test_an_open_feedback_loop_draws_a_warning_naming_the_input(ssp_path, here, capsys):
    path = _ssp_with(ssp_path, here, ssd=_replace('<ssd:Connection startElement="vehicle" startConnector="attitude" '
                                                   'endElement="sensor" endConnector="attitude"/>', ""))
    assert cli.main(_run(path)) == 0
    captured = capsys.readouterr()
    assert captured.err == ("cosim: warning: input sensor.attitude has no connection in the SSD: it stays at its "
                            "start value 0.0 (an open loop?)\n")
    assert "[WARNING] sensor: input sensor.attitude has no connection" in captured.out
    with pytest.warns(CosimWarning, match="input sensor.attitude has no connection"):
        simulate(path, stop_time=0.1)
    with warnings.catch_warnings():
        warnings.simplefilter("error", CosimWarning)
        simulate(ssp_path, stop_time=0.1)  # the default system has every input connected


# checkpoints: checked before anything is resumed


def _edited_checkpoint(source: Path, target: Path, edit) -> Path:
    with np.load(source) as archive:
        arrays = {key: archive[key] for key in archive.files}
    header = json.loads(arrays["configuration"].tobytes())
    edit(arrays, header)
    arrays["configuration"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    with open(target, "wb") as stream:
        np.savez(stream, **arrays)
    return target


def _other_mass(arrays, header):
    index = header["slaves"].index("vehicle")
    state = arrays[f"state.{index}"].tobytes()
    assert b'"mass":50.0' in state
    arrays[f"state.{index}"] = np.frombuffer(state.replace(b'"mass":50.0', b'"mass":60.0'), dtype=np.uint8)


CHECKPOINT_CASES = {
    "missing state": (lambda arrays, header: arrays.pop("state.2"),
                      "bad.ckpt: not a complete checkpoint (array 'state.2' is missing)"),
    "missing rows": (lambda arrays, header: arrays.pop("rows.0"), "array 'rows.0' is missing"),
    "overrides not a list": (lambda arrays, header: header.update(overrides=5),
                             "bad.ckpt: checkpoint field 'overrides' is 5"),
    "stop time a string": (lambda arrays, header: header.update(stop_time="2"),
                           "bad.ckpt: checkpoint field 'stop_time' is '2'"),
    "slaves not names": (lambda arrays, header: header.update(slaves=3), "checkpoint field 'slaves' is 3"),
    "tick not an integer": (lambda arrays, header: arrays.update(tick=np.array(2.5)),
                            "checkpoint array 'tick' is float64"),
    "reversed ticks": (lambda arrays, header: arrays.update({"rows.0": arrays["rows.0"][::-1].copy()}),
                       "bad.ckpt: checkpoint rows are not ticks 0..20 in order"),
    "rows of another shape": (lambda arrays, header: arrays.update({"rows.1": arrays["rows.1"][:, :2].copy()}),
                              "checkpoint result block"),
    "another parameter in an FMU state": (_other_mass, "bad.ckpt: the FMU state of vehicle holds mass = 60.0, "
                                                       "this run has 50.0"),
}


@pytest.mark.parametrize("case", sorted(CHECKPOINT_CASES))
def test_a_checkpoint_that_does_not_fit_the_run_is_refused_before_resuming(ssp_path, here, capsys, case):
    edit, message = CHECKPOINT_CASES[case]
    simulate(ssp_path, stop_time=2, checkpoint=here / "good.ckpt", checkpoint_every=1.0)
    taken = checkpoint.load(here / "good.ckpt")
    assert taken.tick == 40
    # the mid-run checkpoint: tick 20 of 40
    checkpoint.save(here / "good.ckpt", checkpoint.Checkpoint(
        taken.configuration, 20, taken.states, [taken.rows[0][:21]] + [block[:21] for block in taken.rows[1:]]))
    _edited_checkpoint(here / "good.ckpt", here / "bad.ckpt", edit)
    _cli(capsys, _run(ssp_path, "--resume", "bad.ckpt"), message, out=here / "out")
    assert not (here / "out" / "fine_pointing.csv").exists()


# campaigns: checked against the SSP before the first run


CAMPAIGN = """
[campaign]
ssp = "{ssp}"
stop_time = 2.0
runs = 1
seed = 1
metrics = ["noise_rms_0_2"]
output = "out"
"""


@pytest.mark.parametrize("extra, message", [
    ("requirement = { metric = 'noise_rms_0_2', below = nan }", "c.toml [campaign]: 'below' must be a finite number"),
    ("stop_time = inf", "'stop_time' must be a finite number, got inf"),
    ("step_size = 0.04", "controller.sample_period = 0.5 s is not a whole multiple of the step 0.04 s"),
    ("parameter_set = 'fine_pointng'", "c.toml: parameter_set 'fine_pointng' is not in tethered_pointing.ssp "
                                       "(did you mean 'fine_pointing'?)"),
    ("runs = 100000000", "c.toml: 100000000 runs (100000000 per grid point), more than the limit of 100000 "
                         "(raise it with --max-runs"),
    ("[distributions]\n'vehicle.table_tilt' = { kind = 'normal', mean = nan, std = 1e-5 }",
     "distribution 'vehicle.table_tilt': 'mean' must be a finite number, got nan"),
    ("[distributions]\n'vehicle.table_tilt' = { kind = 'normal', mean = 5e-4, std = inf }",
     "'std' must be a finite number, got inf"),
    ("[parameters]\n'sensor.noise_rms' = -1e-6", "c.toml: the run: sensor: exitInitializationMode failed at t = 0.0 s: "
                                               "noise_rms must be non-negative and finite, got -1e-06 rad"),
    ("[grid]\n'sensor.noise_rms' = [1e-6, -1e-6]", "c.toml: sensor.noise_rms=-1e-06: sensor: exitInitializationMode"),
    ("[distributions]\n'sensor.noise_rms' = { kind = 'uniform', low = -1e-6, high = 1e-6 }",
     "c.toml: sensor.noise_rms=-5.744246145636762e-07: sensor: exitInitializationMode failed"),
    ("runs = 3\n[distributions]\n'sensor.noise_rms' = { kind = 'choice', values = [2e-6, 3e-6, -1e-6] }",
     "c.toml: the draw sensor.noise_rms=-1e-06: sensor: exitInitializationMode"),  # every value is tried
    ("[grid]\n'sensor.seed' = [1, 4294967297]", "c.toml: 'sensor.seed': 4294967297 is outside the range of an FMI "
                                                "Integer"),
    ("[grid]\n'vehicle.max_step' = [1e-9]", "vehicle.max_step=1e-09: vehicle: doStep failed at t = 0.0 s"),
])
def test_a_campaign_the_fmus_would_refuse_is_refused_before_the_first_run(ssp_path, here, capsys, extra, message):
    text = CAMPAIGN.format(ssp=ssp_path.as_posix())
    if extra.startswith("runs = 3\n"):
        text, extra = text.replace("runs = 1", "runs = 3"), extra.partition("\n")[2]
    if extra.startswith("["):
        text += extra + "\n"
    else:
        key = extra.partition(" ")[0]
        text = "\n".join(line for line in text.splitlines() if not line.startswith(key + " ")) + "\n"
        text = text.replace("[campaign]\n", f"[campaign]\n{extra}\n")
    (here / "c.toml").write_text(text)
    _cli(capsys, ["campaign", "c.toml", "--no-progress", "--workers", "1"], message)
    assert not (here / "out").exists()


@pytest.mark.parametrize("case, message", [
    ("not UTF-8", "c.toml: not a UTF-8 text file (byte 10 is 0xff)"),
    ("a folder", "c.toml: a folder, not a campaign file"),
    ("output names a file", "/out: not a folder"),
])
def test_a_campaign_file_or_output_that_is_not_one_is_one_line(ssp_path, here, capsys, case, message):
    text = CAMPAIGN.format(ssp=ssp_path.as_posix())
    if case == "not UTF-8":
        (here / "c.toml").write_bytes(b"# comment \xff\n" + text.encode())
    elif case == "a folder":
        (here / "c.toml").mkdir()
    else:
        (here / "c.toml").write_text(text)
        (here / "out").write_text("a file\n")
    _cli(capsys, ["campaign", "c.toml", "--no-progress"], message)


@pytest.mark.parametrize("line, message", [
    (b"\xff\xfe{}\n", "runs.jsonl: line 2 is not UTF-8 text"),
    (b"[1, 2]\n", "runs.jsonl: line 2 is not a record of a campaign journal"),
    (b'{"run": 0, "status": "ok"}\n', "runs.jsonl: line 2 is not a record of a campaign journal"),
    (b'{"key": "k", "status": "ok", "attempts": 1, "error": "", "metrics": {"m": "x"}}\n', "line 2 is not a record"),
])
def test_a_journal_line_that_is_not_a_record_is_one_line(ssp_path, here, capsys, line, message):
    (here / "c.toml").write_text(CAMPAIGN.format(ssp=ssp_path.as_posix()))
    (here / "out").mkdir()
    (here / "out" / campaign.JOURNAL).write_bytes(b'{"key": "cut sh' + b"\n" + line)  # a cut line is fine
    _cli(capsys, ["campaign", "c.toml", "--no-progress", "--workers", "1"], message)


def test_replicates_with_the_same_inputs_have_keys_of_their_own(tmp_path):
    (tmp_path / "c.toml").write_text(CAMPAIGN.format(ssp="x.ssp").replace("runs = 1", "runs = 3"))
    specs = campaign.run_specs(campaign.load_campaign(tmp_path / "c.toml"), "digest")
    assert [spec.options.parameters for spec in specs] == [()] * 3
    assert len({spec.key for spec in specs}) == 3


def test_a_campaign_whose_runs_failed_ends_with_a_summary_line_and_status_1(ssp_path, here, capsys):
    # an unstable design: it passes every check before the run and fails at 35.7 s, retried once
    text = CAMPAIGN.format(ssp=ssp_path.as_posix()).replace("stop_time = 2.0", "stop_time = 40.0")
    (here / "c.toml").write_text(text.replace('["noise_rms_0_2"]', '["noise_rms_0_40"]') +
                                 "[parameters]\n'controller.sample_period' = 0.1\n'controller.time_constant' = 8.0\n")
    _cli(capsys, ["campaign", "c.toml", "--no-progress", "--workers", "1"],
         f"cosim: error: 1 of 1 runs failed after a retry; their errors are in {here / 'out' / 'results.csv'}",
         status=1, out=here / "out")
    record = json.loads((here / "out" / campaign.JOURNAL).read_text().splitlines()[0])
    assert record["attempts"] == 2 and record["error"].startswith(
        "controller: doStep failed at t = 35.7 s: command would be inf m")


# concurrency: one process writes into an output folder at a time


def _child(ssp_path, cwd, *arguments, tmpdir=None):
    env = dict(os.environ, **({"TMPDIR": str(tmpdir)} if tmpdir is not None else {}))
    return subprocess.Popen([sys.executable, "-m", "cosim_cli", *[str(a) for a in arguments]], cwd=cwd, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def _wait_for(condition, process, timeout=60.0):
    deadline = time.monotonic() + timeout
    while not condition():
        assert process.poll() is None, process.stderr.read().decode()
        assert time.monotonic() < deadline, "the child never got there"
        time.sleep(0.01)


def _same(a, b):
    return a.dtype.names == b.dtype.names and all(np.array_equal(a[n], b[n]) for n in a.dtype.names)


def test_two_runs_into_one_folder_never_mix(ssp_path, here, capsys):
    from cosim.recorder import read_csv

    first = _child(ssp_path, here, "run", ssp_path, "--stop-time", "300", "--no-plot", "--out", "out",
                   "--set", "sensor.seed=7")
    _wait_for(lambda: (here / "out" / outputs.LOCK).exists(), first)
    error = _cli(capsys, _run(ssp_path, "--set", "sensor.seed=8"), "--out out: another cosim process is writing "
                 f"into this folder (pid {first.pid}: ", out=here / "out")
    assert "wait for it to finish or choose another folder" in error
    assert first.wait(timeout=120) == 0, first.stderr.read().decode()
    reference = simulate(ssp_path, stop_time=300, parameters={"sensor.seed": 7}).data
    assert _same(read_csv(here / "out" / "fine_pointing.csv"), reference)
    assert _tree(here / "out") == {Path("fine_pointing.csv")}  # the lock went with its run


def test_a_killed_holder_leaves_no_stuck_lock_and_a_campaign_folder_is_held_too(ssp_path, here, capsys):
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time; from cosim import outputs\n"
                               "with outputs.hold(sys.argv[1]):\n    print('held', flush=True); time.sleep(60)",
                               str(here / "out")], stdout=subprocess.PIPE)
    assert holder.stdout.readline() == b"held\n"
    (here / "c.toml").write_text(CAMPAIGN.format(ssp=ssp_path.as_posix()))
    _cli(capsys, ["campaign", "c.toml", "--no-progress", "--workers", "1"],
         "another cosim process is writing into this folder")
    holder.kill()
    holder.wait()
    assert (here / "out" / outputs.LOCK).exists()  # killed: the file stays, its lock does not
    assert cli.main(_run(ssp_path)) == 0


# interruption: SIGINT and SIGTERM end a run between two steps


def _rows_are_a_prefix_of(path, reference):
    from cosim.recorder import read_csv

    text = path.read_text()
    assert text.endswith("\n")  # never a cut row
    data = read_csv(path)
    assert len(data) <= len(reference)
    assert _same(data, reference[:len(data)])
    return len(data)


def test_sigint_and_sigterm_at_twenty_random_moments_end_in_interrupted(ssp_path, here, capsys, monkeypatch):
    arguments = _run(ssp_path, "--stop-time", "100")
    reference = simulate(ssp_path, stop_time=100).data
    durations = []
    for _ in range(3):  # the fastest of three: the moments below then fall inside a run, however the host drifts
        started = time.monotonic()
        assert cli.main(arguments) == 0
        durations.append(time.monotonic() - started)
    duration = min(durations)
    capsys.readouterr()
    late = []  # a signal that comes after the run must not end pytest
    previous = {number: signal.signal(number, lambda *a: late.append(a)) for number in (signal.SIGINT, signal.SIGTERM)}
    generator = np.random.default_rng(13)
    outcomes = []
    original = interruption.GRACE
    try:
        for moment in range(20):
            # half with the grace period, half without: then the signal raises wherever the main thread is,
            # inside an FMU's Python code most of the time, and the failed call must still be an interruption
            monkeypatch.setattr(interruption, "GRACE", original if moment % 2 else 0.0)
            number = (signal.SIGINT, signal.SIGTERM)[moment % 4 // 2]
            folder = here / f"m{moment}"
            arguments[arguments.index("--out") + 1] = str(folder)
            before, arrived = _scratch_entries(), len(late)
            timer = threading.Timer(generator.uniform(0.0, duration), os.kill, (os.getpid(), number))
            timer.start()
            status = cli.main(arguments)
            timer.join()
            captured = capsys.readouterr()
            if len(late) > arrived:  # it came after the run: the run is whole
                assert status == 0
                continue
            assert status == 128 + number, captured.err
            assert captured.err == "cosim: interrupted\n"
            csv = folder / "fine_pointing.csv"
            rows = _rows_are_a_prefix_of(csv if csv.exists() else partial_path(csv), reference) \
                if csv.exists() or partial_path(csv).exists() else 0
            assert not (folder / outputs.LOCK).exists()
            if moment % 2:  # taken between steps: the run's cleanup ran whole, the .ssp's extraction went with it
                assert _scratch_entries() <= before
            # (forced, the signal may cut the cleanup short: what is left is in the process's folder, which
            # goes when the process ends; the command line then ends at once: the subprocess tests below)
            outcomes.append((number, rows))
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)
    assert len(outcomes) >= 14, outcomes  # most moments fell inside the run
    assert any(0 < rows < len(reference) for _, rows in outcomes), outcomes  # some during the stepping
    assert {number for number, _ in outcomes} == {signal.SIGINT, signal.SIGTERM}


def test_an_fmu_call_that_failed_because_of_the_signal_is_an_interruption(fmu_paths, tmp_path):
    from test_reliability import _slave

    slave = _slave(fmu_paths["StepperTable"], tmp_path)
    slave.initialize(0.0, 10.0)
    slave._log.append(LogRecord("unit", "ERROR", "logInterrupted", "fmi2DoStep: interrupted (KeyboardInterrupt)"))
    with pytest.raises(Interrupted) as raised:
        slave.raise_step_failure("fmi2DoStep", 3)  # the native layer's log: KeyboardInterrupt inside the FMU's Python
    assert raised.value.signal == signal.SIGINT and raised.value.exit_status == 130
    slave.terminate()
    slave = _slave(fmu_paths["StepperTable"], tmp_path, "second")
    slave.initialize(0.0, 10.0)
    with pytest.raises(Interrupted):
        with interruption.deferred():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.01)  # the signal is deferred: recorded, nothing raised
            slave.inputs.values["Real"][0] = math.nan
            slave.set_inputs()  # a call that fails while a signal is pending is the interruption
    assert slave.failed
    slave.terminate()


def test_a_deferred_signal_waits_for_a_safe_point_and_no_longer_than_the_grace_period(monkeypatch):
    monkeypatch.setattr(interruption, "GRACE", 0.2)
    with pytest.raises(Interrupted) as raised:
        with interruption.deferred():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)
            assert interruption.pending() == signal.SIGINT  # recorded, nothing raised yet
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline:  # an FMU stuck in its Python code
                sum(range(1000))
    assert raised.value.signal == signal.SIGINT
    assert interruption.pending() is None and signal.getsignal(signal.SIGINT) is signal.default_int_handler


# temporary folders: none left after a success, a failure, an interruption; a killed run's swept by the next


SEQUENCE = """
import sys
from cosim_cli.main import main
ssp, toml = sys.argv[1:3]
statuses = [main(["run", ssp, "--stop-time", "2", "--no-plot", "--out", "ok"]),
            main(["run", ssp, "--stop-time", "2", "--no-plot", "--out", "failed", "--set", "vehicle.max_step=1e-9"]),
            main(["campaign", toml, "--no-progress", "--workers", "2"])]
sys.exit(0 if statuses == [0, 2, 1] else 1)
"""


def test_no_temporary_folder_is_left_after_success_failure_interruption_or_a_kill(ssp_path, here, monkeypatch):
    folders = {name: here / name for name in ("sequence", "campaign", "ctrl-c", "killed")}
    for folder in folders.values():
        (folder / "tmp").mkdir(parents=True)
    # two runs of the same point: one fine, one with a design that fails during its run
    text = CAMPAIGN.format(ssp=ssp_path.as_posix()).replace("stop_time = 2.0", "stop_time = 40.0").replace(
        '["noise_rms_0_2"]', '["noise_rms_0_40"]') + ("[parameters]\n'controller.sample_period' = 0.1\n"
                                                      "[grid]\n'controller.time_constant' = [0.2, 8.0]\n")
    (folders["sequence"] / "c.toml").write_text(text)
    (folders["campaign"] / "c.toml").write_text(text.replace("runs = 1", "runs = 20"))
    env = lambda folder: dict(os.environ, TMPDIR=str(folder / "tmp"))  # noqa: E731
    sequence = subprocess.Popen([sys.executable, "-c", SEQUENCE, str(ssp_path), "c.toml"], cwd=folders["sequence"],
                                env=env(folders["sequence"]), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    interrupted = _child(ssp_path, folders["campaign"], "campaign", "c.toml", "--no-progress", "--workers", "2",
                         tmpdir=folders["campaign"] / "tmp")
    ctrl_c = subprocess.Popen([sys.executable, "-m", "cosim_cli", *_run(ssp_path, "--stop-time", "20000")],
                              cwd=folders["ctrl-c"], env=env(folders["ctrl-c"]), stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, start_new_session=True)
    killed = _child(ssp_path, folders["killed"], *_run(ssp_path, "--stop-time", "20000"),
                    tmpdir=folders["killed"] / "tmp")
    for process, folder in ((ctrl_c, folders["ctrl-c"]), (killed, folders["killed"])):
        _wait_for(lambda: partial_path(folder / "out" / "fine_pointing.csv").exists(), process, timeout=120)
    os.killpg(ctrl_c.pid, signal.SIGINT)  # Ctrl-C in a terminal: the whole process group
    killed.kill()
    journal = folders["campaign"] / "out" / campaign.JOURNAL
    _wait_for(lambda: journal.exists() and journal.stat().st_size > 0, interrupted, timeout=120)
    interrupted.send_signal(signal.SIGTERM)  # to the campaign's process alone: it stops its workers
    assert interrupted.wait(timeout=60) == 143 and interrupted.stderr.read() == b"cosim: interrupted\n"
    assert ctrl_c.wait(timeout=60) == 130 and ctrl_c.stderr.read() == b"cosim: interrupted\n"
    assert sequence.wait(timeout=300) == 0, sequence.stderr.read().decode()
    killed.wait()
    for name in ("sequence", "campaign", "ctrl-c"):
        assert not list((folders[name] / "tmp").iterdir()), name
    assert campaign.read_journal(journal)  # the runs that finished are kept, whole
    # a killed run cannot clean up: its folder, whose lock died with it, goes when the next process starts
    left = list((folders["killed"] / "tmp").iterdir())
    assert [p.name.startswith(scratch.PREFIX) for p in left] == [True]
    monkeypatch.setattr(tempfile, "tempdir", str(folders["killed"] / "tmp"))
    mine = scratch.process_folder()
    assert list((folders["killed"] / "tmp").iterdir()) == [mine]
    scratch.remove_process_folder(str(folders["killed"] / "tmp"))
    assert not list((folders["killed"] / "tmp").iterdir())


# the command line's conventions (issue 12, item 5)


def test_info_lists_variables_units_parameter_sets_and_the_default_experiment(ssp_path, fmu_paths, capsys):
    assert cli.main(["info", str(fmu_paths["Autocollimator"])]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("Autocollimator.fmu: FMI 2.0 co-simulation FMU, model Autocollimator")
    assert "default experiment: start 0 s, stop 500 s, step 0.05 s" in printed
    assert re.search(r"noise_rms +parameter +Real +rad \(arcsec\) +3\.6361", printed)
    assert cli.main(["info", str(ssp_path)]) == 0
    printed = capsys.readouterr().out
    assert "parameter sets (--params): fine_pointing (" in printed and "no_cm_estimation (" in printed
    assert "vehicle.attitude -> sensor.attitude" in printed and "component vehicle: AirBearingVehicle.fmu" in printed
    assert re.search(r"mass +parameter +Real +kg +50", printed)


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
    _cli(capsys, ["validate", _write_zip(here / "bad.ssp", members)], "bad.ssp: with parameter set "
         "'no_cm_estimation': sensor: exitInitializationMode failed at t = 0.0 s: noise_rms must be non-negative")


def test_output_variables_and_interval_record_the_chosen_columns_and_points_exactly(ssp_path, here, capsys):
    from cosim.recorder import read_csv

    assert cli.main(_run(ssp_path, "--out", "all")) == 0
    assert cli.main(_run(ssp_path, "--out", "some", "--output-variables", "vehicle.attitude", "sensor.in_range",
                         "--output-interval", "0.15")) == 0
    printed = capsys.readouterr().out
    assert "the comparison with the paper and the figure need every output at every step; left out" in printed
    every = (here / "all" / "fine_pointing.csv").read_text().splitlines()
    some = (here / "some" / "fine_pointing.csv").read_text().splitlines()
    columns = every[0].split(",")
    chosen = [columns.index(name) for name in ("time", "vehicle.attitude", "sensor.in_range")]
    rows = list(range(1, len(every), 3)) + [len(every) - 1]  # every third point, and the last (2 s)
    assert some[0] == "time,vehicle.attitude,sensor.in_range"
    assert some[1:] == [",".join(every[row].split(",")[i] for i in chosen) for row in rows]
    assert len(read_csv(here / "some" / "fine_pointing.csv")) == 15
    # the default is untouched: the same bytes as the API's own CSV
    simulate(ssp_path, stop_time=2, output=here / "api.csv")
    assert (here / "api.csv").read_text().splitlines() == every


def test_a_run_shows_a_progress_bar_on_a_terminal_only(ssp_path, here, monkeypatch):
    from cosim import simulation
    from cosim.observers import ProgressBar

    given = []
    real = simulation.simulate
    monkeypatch.setattr(simulation, "simulate", lambda *a, **k: given.append(k["observers"]) or real(*a, **k))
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
    assert "cosim run" in terminal.getvalue() and "step" in terminal.getvalue()


def test_closing_stdout_early_is_not_an_error(ssp_path, here, monkeypatch):
    read, write = os.pipe()
    os.close(read)  # `cosim run | head -1` once head has gone
    stream = open(write, "w", buffering=1)
    monkeypatch.setattr(sys, "stdout", stream)
    assert cli.main(_run(ssp_path)) == 0
    assert (here / "out" / "fine_pointing.csv").exists()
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
