"""Tests of ``taxisim profile synth|psd|fit`` through mbs.cli.main."""
import json

import numpy as np
import pytest

from mbs.cli import main
from mbs.cli.output import MANIFEST
from profiles.profile_io import MEASURED_PROFILE, load_profile
from tests.conftest import assert_png

MEASURED = str(MEASURED_PROFILE)


def test_synth_csv_default_tracks_and_npz(tmp_path, capsys):
    out = tmp_path / "s.csv"
    assert main(["profile", "synth", "--length", "300", "--seed", "3", "--out", str(out)]) == 0
    p = load_profile(out)
    np.testing.assert_allclose(p.y_offsets, [0.0, 2.86, -2.86])  # the B737-800's wheel tracks
    assert p.provenance["seed"] == 3 and p.provenance["model"] == "asphalt"
    assert "3 tracks" in capsys.readouterr().out
    npz = tmp_path / "s.npz"
    assert main(["profile", "synth", "--length", "300", "--seed", "3", "--out", str(npz)]) == 0
    np.testing.assert_array_equal(load_profile(npz).tracks, p.tracks)
    assert main(["profile", "synth", "--pavement", "cement-china", "--tracks", "0,1.5", "--length", "200",
                 "--dx", "0.1", "--band", "0.02", "5", "--amplitudes", "gaussian", "--out", str(out)]) == 0
    q = load_profile(out)
    assert q.ntracks == 2 and q.dx == pytest.approx(0.1) and q.provenance["amplitudes"] == "gaussian"


def test_synth_bad_extension(tmp_path, capsys):
    assert main(["profile", "synth", "--out", str(tmp_path / "s.txt")]) == 2
    assert "expected a .csv or .npz" in capsys.readouterr().err


def test_psd_of_measured_profile(tmp_path, capsys):
    out = tmp_path / "psd"
    assert main(["profile", "psd", MEASURED, "--units", "m", "--highpass", "100", "--despike", "--out", str(out)]) == 0
    assert {f.name for f in out.iterdir()} == {"psd.csv", "bands.csv", "psd.png", MANIFEST}
    d = np.loadtxt(out / "psd.csv", delimiter=",", comments="#", skiprows=2)
    assert np.all(d[:, 1] > 0) and np.all(np.isfinite(d))
    assert np.all(d[:, 2] <= d[:, 1]) and np.all(d[:, 1] <= d[:, 3])


def test_fit_of_measured_profile(tmp_path, capsys):
    out = tmp_path / "fit"
    assert main(["profile", "fit", MEASURED, "--units", "m", "--model", "asphalt", "--out", str(out)]) == 0
    res = json.loads((out / "fit.json").read_text())
    assert res["model"] == "asphalt" and set(res["params"]) == {"C", "alpha", "w"}
    assert res["fixed"] == ["alpha"] and len(res["band_cpm"]) == 2 and 0.9 < res["r2"] <= 1.0
    assert_png(out / "fit.png")
    print(capsys.readouterr().out)
    assert main(["profile", "fit", MEASURED, "--units", "m", "--model", "cement", "--band", "0.05", "1.5",
                 "--out", str(out)]) == 0
    res = json.loads((out / "fit.json").read_text())
    assert res["band_cpm"] == [0.05, 1.5] and res["params"]["n0"] == 0.1


def test_fit_band_too_low_for_profile(tmp_path, capsys):
    out = tmp_path / "fit"
    assert main(["profile", "fit", MEASURED, "--units", "m", "--model", "asphalt", "--band", "0.001", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "profile is 544 m long" in err and "needs a profile at least 3000 m long" in err
    assert not out.exists()
    assert main(["profile", "psd", MEASURED, "--units", "m", "--welch-segment-m", "600", "--out", str(out)]) == 2
    assert "at least 600 m long" in capsys.readouterr().err


def test_bad_files_exit_2_with_line(tmp_path, capsys):
    bad = tmp_path / "bad.txt"
    bad.write_text("0 1\n0.25 2\n0.5 x\n")
    out = tmp_path / "o"
    assert main(["profile", "psd", str(bad), "--out", str(out)]) == 2
    assert "line 3, column 2" in capsys.readouterr().err
    assert main(["profile", "fit", str(tmp_path / "none.txt"), "--model", "iso", "--out", str(out)]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["profile", "fit", MEASURED, "--units", "m", "--model", "gravel", "--out", str(out)]) == 2
    assert "unknown fit model 'gravel'" in capsys.readouterr().err
    assert not out.exists()


def test_unknown_or_wrong_unit_is_refused_with_the_evidence(tmp_path, capsys):
    mm = tmp_path / "mm.txt"
    d = np.loadtxt(MEASURED)
    mm.write_text("\n".join(f"{a} {1e3 * b}" for a, b in d))
    out = tmp_path / "o"
    assert main(["profile", "psd", str(mm), "--out", str(out)]) == 2  # the file does not say: never guess
    err = capsys.readouterr().err
    assert "does not name its units" in err and "stations every 0.25" in err and len(err.splitlines()) == 1
    assert main(["profile", "psd", str(mm), "--units", "m", "--out", str(out)]) == 2  # 301 m std: not metres
    assert "taxisim: error:" in capsys.readouterr().err and not out.exists()
    assert main(["profile", "psd", str(mm), "--distance-units", "m", "--elevation-units", "mm", "--out",
                 str(out)]) == 0
    assert "warning" not in capsys.readouterr().err


def _prepared(highpass=None):
    """The measured profile as `profile psd|fit` prepare it: detrend, then the high-pass (None: none)."""
    from profiles.preprocess import detrend
    from profiles.preprocess import highpass as hp
    from profiles.profile_io import read_profile
    prof = detrend(read_profile(MEASURED, distance_unit="m", elevation_unit="m"))
    return prof if highpass is None else hp(prof, highpass)


def test_default_highpass_is_the_synthesis_band_and_is_applied_and_stated(tmp_path, capsys):
    from mbs.cli.profile import DEFAULT_HIGHPASS_M
    from profiles.synthesis import DEFAULT_BAND
    assert DEFAULT_HIGHPASS_M == 1.0 / DEFAULT_BAND[0]
    out = tmp_path / "psd"
    assert main(["profile", "psd", MEASURED, "--units", "m", "--out", str(out)]) == 0
    stdout = capsys.readouterr().out
    said = f"zero-phase high-pass {DEFAULT_HIGHPASS_M:g} m"
    assert f"preprocessing: linear detrend; {said}" in stdout
    assert said in (out / "psd.csv").read_text().splitlines()[0] and said in (out / "bands.csv").read_text()
    # the rms printed is the high-passed profile's (roughness), not the detrended one's (vertical alignment)
    rms_hp = 1e3 * np.std(_prepared(DEFAULT_HIGHPASS_M).tracks[0])
    rms_raw = 1e3 * np.std(_prepared(None).tracks[0])
    assert f"rms {rms_hp:.3g} mm after preprocessing" in stdout and rms_raw > 10 * rms_hp
    # the PSD written is that of the high-passed profile
    from profiles.estimation import welch_psd
    d = np.loadtxt(out / "psd.csv", delimiter=",", comments="#", skiprows=2)
    np.testing.assert_allclose(d[:, 1], welch_psd(_prepared(DEFAULT_HIGHPASS_M), None, 0.95).gd[0], rtol=1e-8)
    # --highpass 0: none, and said so
    assert main(["profile", "psd", MEASURED, "--units", "m", "--highpass", "0", "--out", str(out)]) == 0
    stdout = capsys.readouterr().out
    assert "preprocessing: linear detrend\n" in stdout and f"rms {rms_raw:.3g} mm" in stdout
    assert "high-pass" not in (out / "psd.csv").read_text().splitlines()[0]
    assert main(["profile", "psd", MEASURED, "--units", "m", "--highpass", "-5", "--out", str(out)]) == 2
    assert "--highpass must be a wavelength >= 0" in capsys.readouterr().err


def test_fit_states_the_preprocessing_and_keeps_the_band_above_the_highpass(tmp_path, capsys):
    from mbs.cli.profile import DEFAULT_HIGHPASS_M, HIGHPASS_BAND_FACTOR
    out = tmp_path / "fit"
    assert main(["profile", "fit", MEASURED, "--units", "m", "--model", "iso", "--despike", "--out", str(out)]) == 0
    res = json.loads((out / "fit.json").read_text())
    steps = [s["step"] for s in res["processing"]]
    assert steps == ["despike", "detrend", "highpass"]  # despiked on reading (issue 19 item 8)
    assert res["processing"][2]["cutoff_wavelength_m"] == DEFAULT_HIGHPASS_M
    assert res["preprocessing"] == (f"despiked ({sum(len(x) for x in res['processing'][0]['x_m'])} spikes); "
                                    f"linear detrend; zero-phase high-pass {DEFAULT_HIGHPASS_M:g} m")
    assert f"preprocessing: {res['preprocessing']}" in capsys.readouterr().out
    # a band reaching below where the high-pass attenuates is refused; without the high-pass it is fitted
    low = 0.5 * HIGHPASS_BAND_FACTOR / DEFAULT_HIGHPASS_M
    argv = ["profile", "fit", MEASURED, "--units", "m", "--model", "asphalt", "--band", f"{low:g}", "1"]
    assert main(argv + ["--out", str(out)]) == 2
    assert f"the high-pass at {DEFAULT_HIGHPASS_M:g} m attenuates Gd below" in capsys.readouterr().err
    assert main(argv + ["--highpass", "0", "--out", str(out)]) == 0
    assert json.loads((out / "fit.json").read_text())["band_cpm"][0] == pytest.approx(low)


def test_default_highpass_on_a_short_profile_says_how_to_go_without(tmp_path, capsys):
    d = np.loadtxt(MEASURED)
    short = tmp_path / "short.txt"
    np.savetxt(short, d[d[:, 0] <= d[0, 0] + 200.0])
    assert main(["profile", "psd", str(short), "--units", "m", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "(the default --highpass 100)" in err and "--highpass 0 for none" in err
    assert main(["profile", "psd", str(short), "--units", "m", "--highpass", "0", "--out", str(tmp_path / "o")]) == 0


@pytest.mark.parametrize("model", ["asphalt", "cement", "iso"])
def test_plot_titles_name_the_file_the_preprocessing_and_units(tmp_path, monkeypatch, model):
    from profiles import plots
    figs = {}
    for name in ("plot_fit", "plot_psd"):
        real = getattr(plots, name)
        monkeypatch.setattr(plots, name, lambda *a, _real=real, _name=name, **kw: figs.setdefault(_name, _real(*a, **kw)))
    assert main(["profile", "fit", MEASURED, "--units", "m", "--model", model, "--out", str(tmp_path / "f")]) == 0
    assert main(["profile", "psd", MEASURED, "--units", "m", "--out", str(tmp_path / "p")]) == 0
    res = json.loads((tmp_path / "f" / "fit.json").read_text())
    fit_title = figs["plot_fit"].axes[0].get_title()
    psd_title = figs["plot_psd"].axes[0].get_title()
    for title in (fit_title, psd_title):
        assert "measured_road_profile_1.txt" in title and "zero-phase high-pass 100 m" in title
    assert "Welch" in psd_title and "segments of 68 m" in psd_title
    # levels in m^3 at the reference frequency, from the fitted parameters (SPEC section 6)
    p = res["params"]
    if model == "asphalt":
        level = 1e-6 * p["C"] / (p["alpha"] ** p["w"] + 0.1 ** p["w"])
        assert f"Gd(0.1 cycles/m) = {level / 1e-6:.3g}e-6 m$^3$" in fit_title
        assert f"= {p['alpha']:.3g} cycles/m (fixed)" in fit_title
    elif model == "cement":
        above = 1e-6 * p["C2"] * 0.1 ** (-p["w2"])
        assert f"Gd(0.1$^+$) = {above / 1e-6:.3g}e-6 m$^3$" in fit_title and "n0 = 0.1 cycles/m (fixed)" in fit_title
    else:
        assert f"Gd(0.1 cycles/m) = {p['gd0'] / 1e-6:.3g}e-6 m$^3$ (class {p['class']})" in fit_title
    assert f"R$^2$ = {res['r2']:.3f}" in fit_title and "C = " not in fit_title.splitlines()[1]


# --- reading options of every command that reads a profile (issue 19, items 7, 8 and 10) -------------------
def _spike_file(folder, gap=True):
    """400 m at 0.25 m: a 7 m and a 1.3 m wave, a +50 m spike at 300 m, and a 0.75 m gap after station 200 m
    (two stations missing) unless ``gap`` is False."""
    x = 0.25 * np.arange(1601)
    if gap:
        x = x[(x <= 200.0) | (x >= 200.75)]
    z = 0.01 * np.sin(2 * np.pi * x / 7.0) + 0.002 * np.sin(2 * np.pi * x / 1.3)
    z[x == 300.0] += 50.0
    path = folder / ("spike_gap.txt" if gap else "spike.txt")
    np.savetxt(path, np.column_stack([x, z]), fmt="%.10g")
    return str(path)


#: every command that reads a profile file, with what it needs besides it (the fast ones)
PROFILE_COMMANDS = {"profile psd": ["profile", "psd", "{f}"], "profile fit": ["profile", "fit", "{f}", "--model", "iso"],
                    "profile iri": ["profile", "iri", "{f}"],
                    "assess": ["assess", "{f}", "--speeds", "50", "--no-plots"],
                    "run": ["run", "--profile", "{f}", "--engine", "fast", "--no-plots"]}


@pytest.mark.parametrize("command", PROFILE_COMMANDS)
def test_every_command_despikes_before_the_plausibility_check_and_names_spikes_and_gaps(cli, tmp_path, command):
    def argv(f):
        return [a.format(f=f) for a in PROFILE_COMMANDS[command]] + ["--units", "m", "--out", tmp_path / "o"]
    code, _, err = cli(*argv(_spike_file(tmp_path, gap=False)))  # the 50 m spike: implausible in metres
    assert code == 2 and "outside the plausible 10 um to 0.5 m" in err and len(err.strip().splitlines()) == 1
    f = _spike_file(tmp_path)
    code, out, err = cli(*argv(f), "--despike")
    assert code == 0, err
    # the spike: 50 m above the mean of its neighbours (whose waves add 50 m +/- 1e-2 m: "+50 m" to 3 digits)
    assert (f"despike {f}: 1 spike (beyond 25 noise sigmas of a 5-point running median), each replaced by linear "
            f"interpolation between its neighbours: track 0 at 300 m (+50 m)") in out
    assert ("1 gap in the stations (spacing 0.25 m) bridged by linear interpolation on the 0.25 m grid: 0.75 m "
            "from 200 to 200.75 m") in err


def test_profile_iri_writes_into_a_default_folder_with_the_output_safety(cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, _ = cli("profile", "iri", MEASURED, "--units", "m")
    folder = tmp_path / "taxisim-out" / "iri"
    assert code == 0 and out.startswith("taxisim-out/iri: iri.csv")
    assert {p.name for p in folder.iterdir()} == {"iri.csv", "iri.png", "summary.json", MANIFEST}
    (folder / "notes.txt").write_text("mine")
    code, _, err = cli("profile", "iri", MEASURED, "--units", "m")
    assert code == 2 and "holds files taxisim did not write (notes.txt)" in err
    assert (folder / "notes.txt").read_text() == "mine"


def test_profile_help_lists_iri(cli, capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    top = capsys.readouterr().out
    assert "IRI" in next(line for line in top.splitlines() if line.strip().startswith("profile"))
    with pytest.raises(SystemExit):
        main(["profile", "--help"])
    text = capsys.readouterr().out
    assert "International Roughness Index per segment (iri)" in text
    with pytest.raises(SystemExit):
        main(["profile", "iri", "--help"])
    assert "default taxisim-out/iri" in capsys.readouterr().out


def test_every_command_that_reads_a_profile_has_the_same_reading_options():
    """One declaration (options.add_profile_reading) for run, assess, profile psd/fit/iri, reproduce and loads."""
    import argparse

    from mbs.cli import build_parser

    commands = {}

    def walk(parser, prefix):
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    walk(sub, [*prefix, name])
        commands[" ".join(prefix)] = {s: a.help for a in parser._actions for s in a.option_strings}
    walk(build_parser(), [])
    reading = ("--units", "--distance-units", "--elevation-units", "--fill", "--despike", "--delimiter", "--columns")
    readers = ("run", "assess", "profile psd", "profile fit", "profile iri", "reproduce", "loads")
    for name in readers:
        assert set(reading) <= set(commands[name]), (name, set(reading) - set(commands[name]))
        for flag in reading:
            assert commands[name][flag] == commands["assess"][flag], (name, flag)
    # and no other command declares any of them (a command that reads a profile is in the list above)
    assert {n for n, opts in commands.items() if set(reading) & set(opts)} == set(readers)
