"""Never lose a user's data, never silently ignore a user's input (SPEC section 14).

Each case asserts the exit status, the message, and that nothing outside taxisim's own files changed
(a digest of the folder before and after).
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from mbs.cli.output import MANIFEST
from profiles.profile_io import MEASURED_PROFILE
from psd_reference.aircraft import DATA_DIR
from tests.conftest import folder_digest
from tests.signalled import Command

MEASURED = MEASURED_PROFILE
FAST_PEM = ("--df", "0.5")  # a coarse grid: these tests are about files, not spectra


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


# --- 1. --out ---------------------------------------------------------------------------------------------
def test_a_folder_with_user_files_is_refused_and_untouched(cli, tmp_path):
    precious = tmp_path / "precious"
    precious.mkdir()
    (precious / "thesis.txt").write_text("keep")
    before = folder_digest(tmp_path)
    code, _, err = cli("pem", *FAST_PEM, "--out", precious)
    assert code == 2
    assert "holds files taxisim did not write (thesis.txt)" in one_line(err) and "--force" in err
    assert folder_digest(tmp_path) == before


def test_force_writes_beside_user_files_and_never_replaces_them(cli, tmp_path):
    folder = tmp_path / "shared"
    folder.mkdir()
    (folder / "thesis.txt").write_text("keep")
    (folder / "psd.png").write_text("the user's own picture")  # a name taxisim would write
    code, _, err = cli("pem", *FAST_PEM, "--out", folder, "--force")
    assert code == 2 and "psd.png" in one_line(err) and "never overwrites a user's file" in err
    assert (folder / "psd.png").read_text() == "the user's own picture"
    os.remove(folder / "psd.png")
    code, _, _ = cli("pem", *FAST_PEM, "--out", folder, "--force")
    assert code == 0 and (folder / "thesis.txt").read_text() == "keep"
    assert set(json.loads((folder / MANIFEST).read_text())["files"]) == {"psd.csv", "psd.png", "summary.json"}


def test_a_previous_result_is_replaced_and_its_old_files_removed(cli, tmp_path):
    out = tmp_path / "o"
    assert cli("pem", *FAST_PEM, "--out", out)[0] == 0
    first = (out / "summary.json").read_text()
    assert cli("pem", *FAST_PEM, "--speed", "50", "--out", out)[0] == 0
    assert (out / "summary.json").read_text() != first
    assert sorted(p.name for p in out.iterdir()) == sorted(["psd.csv", "psd.png", "summary.json", MANIFEST])


def test_a_changed_taxisim_file_counts_as_the_users(cli, tmp_path):
    out = tmp_path / "o"
    assert cli("pem", *FAST_PEM, "--out", out)[0] == 0
    (out / "summary.json").write_text("my notes")
    before = folder_digest(tmp_path)
    code, _, err = cli("pem", *FAST_PEM, "--out", out)
    assert code == 2 and "summary.json" in one_line(err)
    assert folder_digest(tmp_path) == before


def test_out_is_a_file(cli, tmp_path):
    f = tmp_path / "somefile"
    f.write_text("data")
    before = folder_digest(tmp_path)
    code, _, err = cli("pem", *FAST_PEM, "--out", f)
    assert code == 2 and "is a file, not a folder" in one_line(err)
    assert folder_digest(tmp_path) == before


def test_out_dot(cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "notes.txt").write_text("x")
    before = folder_digest(tmp_path)
    code, _, err = cli("pem", *FAST_PEM, "--out", ".")
    assert code == 2 and "did not write" in one_line(err)
    assert folder_digest(tmp_path) == before  # no staging folder left behind
    os.remove(tmp_path / "notes.txt")
    assert cli("pem", *FAST_PEM, "--out", ".")[0] == 0 and (tmp_path / "summary.json").is_file()


def test_files_follow_the_users_umask(cli, tmp_path):
    old = os.umask(0o022)
    try:
        assert cli("pem", *FAST_PEM, "--out", tmp_path / "new" / "o")[0] == 0
        assert cli("profile", "synth", "--length", "200", "--out", tmp_path / "p.csv")[0] == 0
    finally:
        os.umask(old)
    assert (tmp_path / "new").stat().st_mode & 0o777 == 0o755
    assert (tmp_path / "new" / "o").stat().st_mode & 0o777 == 0o755
    for p in (tmp_path / "new" / "o").iterdir():
        assert p.stat().st_mode & 0o777 == 0o644, p
    assert (tmp_path / "p.csv").stat().st_mode & 0o777 == 0o644


def test_single_file_outputs_refuse_a_users_file(cli, tmp_path):
    target = tmp_path / "profile.csv"
    target.write_text("a user's file")
    before = folder_digest(tmp_path)
    code, _, err = cli("profile", "synth", "--length", "200", "--out", target)
    assert code == 2 and "taxisim did not write it" in one_line(err)
    assert folder_digest(tmp_path) == before
    toml = tmp_path / "mine.toml"
    toml.write_text("x")
    code, _, err = cli("calibrate", "--write", toml)
    assert code == 2 and "--force" in one_line(err) and toml.read_text() == "x"


def test_failed_command_leaves_no_staging_folder_and_removes_the_folder_it_made(cli, tmp_path, monkeypatch):
    import mbs.cli.pem as pem_cli

    def boom(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(pem_cli, "write_json", boom)
    code, _, err = cli("pem", *FAST_PEM, "--out", tmp_path / "a" / "b")
    assert code == 1 and "No space left on device" in one_line(err) and "nothing written" in err
    assert list(tmp_path.iterdir()) == []


# --- 2. the aircraft file's gear laws ---------------------------------------------------------------------
def _soft_aircraft(tmp_path) -> Path:
    text = (DATA_DIR / "b737-800.toml").read_text()
    text = text.replace("Kn = 58027.0", "Kn = 29013.5", 1).replace("Cn = 131500.0", "Cn = 65750.0", 1)
    p = tmp_path / "soft.toml"
    p.write_text(text)
    return p


def test_edited_strut_values_recalibrate_the_laws_and_say_so(cli, tmp_path):
    soft = _soft_aircraft(tmp_path)
    # the laws are checked when the file is loaded, whichever engine runs them: the compiled one, the cheaper
    code, stdout, _ = cli("run", "--aircraft", soft, "--engine", "fast", "--duration", "12", "--no-plots",
                          "--out", tmp_path / "soft")
    assert code == 0 and "note: recalibrated the gear laws" in stdout and "Kn 58027 -> 29013.5" in stdout
    used = json.loads((tmp_path / "soft" / "aircraft.json").read_text())
    assert used["gear_law_source"]["source"] == "recalibrated"
    code, stdout, _ = cli("run", "--aircraft", soft, "--keep-gear-laws", "--engine", "fast", "--duration", "12",
                          "--no-plots", "--out", tmp_path / "kept")
    assert code == 0 and "warning:" in stdout and "Kn differs by 50 %" in stdout
    stock = json.loads((tmp_path / "kept" / "aircraft.json").read_text())["gear_laws_used"]
    new = used["gear_laws_used"]
    assert stock["n"]["k1"] != pytest.approx(new["n"]["k1"], rel=0.1)  # really other laws


# --- 3. profile units ----------------------------------------------------------------------------------------
def test_a_profile_without_units_is_refused_and_a_header_is_honoured(cli, tmp_path):
    d = np.loadtxt(MEASURED)
    ft = tmp_path / "feet.txt"
    ft.write_text("\n".join(f"{x / 0.3048:.6f} {z / 0.3048:.6f}" for x, z in d) + "\n")
    before = folder_digest(tmp_path)
    code, _, err = cli("run", "--profile", ft, "--speed", "80", "--out", tmp_path / "o")
    assert code == 2 and "does not name its units" in one_line(err) and "if feet" in err
    assert folder_digest(tmp_path) == before
    named = tmp_path / "named.csv"
    named.write_text("distance_ft,elevation_ft\n" + ft.read_text().replace(" ", ","))
    # the same engine for both reads (the compiled one: the check is the reading, not the engine)
    code, _, _ = cli("run", "--profile", named, "--speed", "80", "--duration", "15", "--no-plots",
                     "--engine", "fast", "--out", tmp_path / "ok")
    assert code == 0
    metres = tmp_path / "m.txt"
    np.savetxt(metres, d)
    assert cli("run", "--profile", metres, "--units", "m", "--speed", "80", "--duration", "15", "--no-plots",
               "--engine", "fast", "--out", tmp_path / "ref")[0] == 0
    a = json.loads((tmp_path / "ok" / "summary.json").read_text())["rms"]
    b = json.loads((tmp_path / "ref" / "summary.json").read_text())["rms"]
    assert a["PSA"] == pytest.approx(b["PSA"], rel=1e-4)  # the same profile, read from feet


# --- 4. Ctrl-C ------------------------------------------------------------------------------------------------
#: how long an interrupted command may take to end here: ten times the 1 s target, which is measured by
#: bench/bench_interrupt.py (a timed test with the target itself fails on a busy shared machine)
INTERRUPT_BOUND_S = 10.0


def test_ctrl_c_on_run_stops_the_run_and_writes_nothing(tmp_path):
    """A 120 s run (tens of seconds of work) ends at the Ctrl-C: exit 130, nothing written."""
    out = tmp_path / "run"
    c = Command(("run", "--duration", 120, "--out", out), tmp_path, tmp_path / "stderr.txt")
    try:
        time.sleep(3.0)  # past the set-up, inside the solve
        res = c.stop(signal.SIGINT, group=False, bound=INTERRUPT_BOUND_S)
    finally:
        c.kill_all()
    assert res["returncode"] == 130 and res["exit_s"] < INTERRUPT_BOUND_S
    assert "interrupted; nothing written" in c.stderr()
    assert not out.exists()


# --- 5. one-line errors instead of tracebacks ------------------------------------------------------------------
@pytest.mark.parametrize("argv,message", [
    (["run", "--aircraft", "{binary}.toml"], "cannot read aircraft file"),
    (["calibrate", "--write", "{dir}"], "is a folder"),
    (["run", "--speed-file", "{binary}"], "binary file; expected a text table of a speed history"),
    (["run", "--duration", "1e5"], "GB of memory, above the limit"),
    (["pem", "--df", "1e-6"], "above the limit"),
    (["nonstationary", "--ds", "0.001"], "exceed the limit"),
    (["profile", "synth", "--length", "1e7", "--out", "{dir}/p.csv"], "exceed the limit"),
])
def test_bad_input_is_one_line_exit_2(cli, tmp_path, argv, message):
    binary = tmp_path / "bin"
    binary.write_bytes(bytes(range(256)) * 4)
    (tmp_path / "bin.toml").write_bytes(bytes(range(256)) * 4)
    folder = tmp_path / "dir"
    folder.mkdir()
    argv = [a.format(binary=binary, dir=folder) for a in argv]
    before = folder_digest(tmp_path)
    code, _, err = cli(*argv, *([] if "--out" in argv or argv[0] == "calibrate" else ["--out", tmp_path / "out"]))
    assert code == 2 and message in one_line(err)
    assert folder_digest(tmp_path) == before


# --- 6. advice that works ------------------------------------------------------------------------------------
def test_minimum_duration_advice_is_the_real_minimum(cli, tmp_path):
    # the lead-in now runs before --duration (SPEC 11); the one minimum left is one period of the 0.1 Hz edge
    code, _, err = cli("run", "--duration", "9", "--out", tmp_path / "o")
    assert code == 2 and "0.1 Hz: 10 s" in one_line(err)


def test_a_replay_runs_the_whole_profile_by_default(cli, tmp_path):
    code, _, _ = cli("run", "--profile", MEASURED, "--units", "m", "--speed", "100", "--no-plots",
                     "--engine", "fast", "--out", tmp_path / "o")
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    length = np.ptp(np.loadtxt(MEASURED)[:, 0])
    # the whole profile: nose wheel on the first station to the mains on the last, CG travel = length + d + e
    assert code == 0 and s["distance_m"] == pytest.approx(length + 15.6, abs=100 / 3.6 * 2e-3)


def test_long_tyre_envelope_runs_and_an_absurd_one_is_refused(cli, tmp_path):
    code, _, _ = cli("run", "--tyre-envelope", "5", "--duration", "12", "--no-plots", "--out", tmp_path / "o")
    assert code == 0
    code, _, err = cli("run", "--tyre-envelope", "50", "--duration", "12", "--out", tmp_path / "x")
    assert code == 2 and "well below a metre" in one_line(err)


# --- 7. conflicting options: in tests/test_cli_errors.py's one bad-input table (exit 2, one line, nothing written)


# --- 8. small ones ----------------------------------------------------------------------------------------------
def test_help_has_no_literal_percent_signs(capsys):
    from mbs.cli import build_parser
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    for name, p in sub.choices.items():
        assert "%%" not in p.format_help(), name
    prof = sub.choices["profile"]
    for name, p in next(a for a in prof._actions if a.dest == "profile_command").choices.items():
        assert "%%" not in p.format_help(), name


def test_seed_error_names_the_option(cli, tmp_path):
    code, _, err = cli("run", "--seed", "-1", "--out", tmp_path / "o")
    assert code == 2 and "--seed must be >= 0, got -1" in one_line(err)


def test_library_warnings_are_one_clean_line(cli, tmp_path):
    # a 3-track file whose tracks differ only slightly: readable; any warning must be one "taxisim: warning:" line
    d = np.loadtxt(MEASURED)
    odd = tmp_path / "odd.txt"
    x = np.delete(d[:, 0], 7)  # one missing station: non-uniform spacing is resampled with a warning
    z = np.delete(d[:, 1], 7)
    np.savetxt(odd, np.column_stack([x, z]))
    code, _, err = cli("profile", "psd", odd, "--units", "m", "--out", tmp_path / "o")
    assert code == 0
    lines = [line for line in err.strip().splitlines() if line]
    assert lines and all(line.startswith("taxisim: warning: ") for line in lines), lines
    assert "warnings.warn" not in err and ".py:" not in err


@pytest.mark.parametrize("argv,message", [
    (["validate", "--quick"], "interrupted; nothing written"),
    (["mc", "--nonlinear", "--engine", "exudyn", "--samples", "50", "--groups", "Cn", "--duration", "30"],
     "samples kept in"),
])
def test_ctrl_c_on_studies_stops_them(tmp_path, argv, message):
    out = tmp_path / "study"
    proc = subprocess.Popen([sys.executable, "-m", "mbs.cli", *argv, "--out", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    time.sleep(8.0)  # inside the first runs (worker processes included)
    t0 = time.perf_counter()
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C reaches the whole process group, workers included
    _, err = proc.communicate(timeout=60)
    assert time.perf_counter() - t0 < INTERRUPT_BOUND_S
    assert proc.returncode == 130 and message in err and "Traceback" not in err
    if argv[0] == "validate":
        assert not out.exists()
    else:
        assert "rerun the same command to resume" in err and (out / "samples.jsonl").is_file()


def test_force_never_deletes_a_taxisim_file_the_user_changed(cli, tmp_path):
    out = tmp_path / "x"
    assert cli("pem", *FAST_PEM, "--out", out)[0] == 0
    with open(out / "psd.csv", "a") as fh:
        fh.write("# my notes\n")
    mine = (out / "psd.csv").read_bytes()
    # another command with --force writes other names: the changed psd.csv is the user's now and stays
    code, _, _ = cli("profile", "fit", MEASURED_PROFILE, "--units", "m", "--model", "asphalt", "--out", out, "--force")
    assert code == 0 and (out / "psd.csv").read_bytes() == mine


def test_force_never_overwrites_a_users_manifest_named_file(cli, tmp_path):
    out = tmp_path / "y"
    out.mkdir()
    (out / MANIFEST).write_text('{"my": "data"}')
    before = folder_digest(tmp_path)
    code, _, err = cli("pem", *FAST_PEM, "--out", out, "--force")
    assert code == 2 and MANIFEST in one_line(err)
    assert folder_digest(tmp_path) == before


def test_a_file_the_user_writes_during_a_run_is_kept(cli, tmp_path, monkeypatch):
    import mbs.cli.pem as pem_cli
    out = tmp_path / "z"
    assert cli("pem", *FAST_PEM, "--out", out)[0] == 0
    real = pem_cli.write_json

    def meanwhile(path, data):  # while the command runs, the user edits the previous summary
        (out / "summary.json").write_text("edited during the run")
        real(path, data)

    monkeypatch.setattr(pem_cli, "write_json", meanwhile)
    code, _, err = cli("pem", *FAST_PEM, "--out", out)
    assert code == 2 and "summary.json" in one_line(err)
    assert (out / "summary.json").read_text() == "edited during the run"


# --- the output folder is checked before any computation (issue 19 item 3) --------------------------------
#: the least each command with a folder --out needs besides it (the rest defaults)
_COMMAND_ARGS = {"assess": [MEASURED, "--units", "m"], "profile psd": [MEASURED, "--units", "m"], "profile fit": [MEASURED, "--units", "m", "--model",
                                                                            "asphalt"],
                 "profile iri": [MEASURED, "--units", "m"]}


def _folder_out_commands():
    """Every (sub)command whose --out is a folder (declared by options.add_out), found in the parser."""
    import argparse

    from mbs.cli import build_parser

    found = []

    def walk(parser, prefix):
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    walk(sub, [*prefix, name])
        outs = [a for a in parser._actions if "--out" in a.option_strings]
        if outs and (outs[0].help or "").startswith("output folder"):
            found.append(" ".join(prefix))
    walk(build_parser(), [])
    return found


def test_every_folder_command_is_listed():
    """The enumeration below sees every command that writes a folder (the test cannot pass by finding none)."""
    assert {"run", "assess", "mc", "validate", "pem", "reproduce", "nonstationary", "profile psd"} <= set(
        _folder_out_commands())


@pytest.mark.parametrize("command", _folder_out_commands())
def test_out_is_refused_before_the_command_computes(command, tmp_path, monkeypatch, capsys):
    """A foreign --out is refused (exit 2) before the command's handler starts: nothing is computed."""
    import mbs.cli as cli_module

    reached = []
    build = cli_module.build_parser

    def build_with_recording_handlers(argv=None):
        parser = build(argv)
        stack = [parser]
        while stack:
            p = stack.pop()
            for action in p._actions:
                if hasattr(action, "choices") and isinstance(action.choices, dict):
                    stack.extend(action.choices.values())
            if p.get_default("func") is not None:
                p.set_defaults(func=lambda args: reached.append(args) or 0)
        return parser

    monkeypatch.setattr(cli_module, "build_parser", build_with_recording_handlers)
    argv = [*command.split(), *map(str, _COMMAND_ARGS.get(command, []))]
    empty = tmp_path / "empty"
    assert cli_module.main([*argv, "--out", str(empty)]) == 0 and len(reached) == 1  # the handler is reached
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.txt").write_text("keep")
    before = folder_digest(tmp_path)
    assert cli_module.main([*argv, "--out", str(mine)]) == 2
    assert len(reached) == 1, "the handler ran although --out was unusable"
    assert "holds files taxisim did not write (thesis.txt)" in one_line(capsys.readouterr().err)
    assert folder_digest(tmp_path) == before


@pytest.mark.parametrize("argv, patched", [
    (["profile", "synth", "--length", "100", "--out"], "profiles.synthesis.synthesize"),
    (["calibrate", "--write"], "psd_reference.statlin.calibrate_gear_laws"),
])
def test_a_one_file_output_is_refused_before_the_command_computes(argv, patched, tmp_path, monkeypatch, cli):
    """profile synth --out FILE and calibrate --write FILE: a user's file is refused before the work starts."""
    import importlib

    module, name = patched.rsplit(".", 1)
    calls = []
    real = getattr(importlib.import_module(module), name)
    monkeypatch.setattr(importlib.import_module(module), name, lambda *a, **k: calls.append(1) or real(*a, **k))
    if argv[0] == "profile":
        monkeypatch.setattr("mbs.cli.profile.synthesize", getattr(importlib.import_module(module), name))
    user_file = tmp_path / "mine.csv"
    user_file.write_text("the user's data\n")
    code, _, err = cli(*argv, user_file)
    assert code == 2 and "taxisim did not write it" in one_line(err)
    assert calls == [], "the computation ran although the output file was refused"
    assert user_file.read_text() == "the user's data\n"
    code, _, _ = cli(*argv, tmp_path / "new.csv")  # the patched function is the one the command calls
    assert code == 0 and calls == [1]
