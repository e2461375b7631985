"""mbs.studies.run: a single run orchestrated in the library; every input checked once, in the library, with
the command line's wording (the CLI only parses, prints and writes).

The expected messages are written out here, as ``taxisim run`` has always printed them (README, issue 21):
each case checks that the library raises exactly that message as an InputError, and that the command
prints it as its one error line with exit status 2.
"""
from __future__ import annotations

import re

import pytest

from mbs.cli import main
from mbs.studies import run as R
from profiles.errors import InputError
from psd_reference.aircraft import load_aircraft

#: (options, the one error line); one case per kind of check the library makes
CASES = [
    # options the run would ignore (conflicts)
    ({"scenario": "takeoff", "speed": 80.0}, ["--scenario", "takeoff", "--speed", "80"],
     "--scenario takeoff has its own speed history (SPEC section 9): drop --speed"),
    ({"sink": 2.0}, ["--sink", "2"], "--sink describe(s) a touchdown: add --scenario touchdown or drop it"),
    ({"units": "m"}, ["--units", "m"], "--units describe(s) a --profile file; none is given"),
    # a positive number
    ({"step": -1e-3}, ["--step", "-0.001"], "--step must be positive [s], got -0.001"),
    ({"duration": 0.0}, ["--duration", "0"], "--duration must be positive [s], got 0"),
    # an upper bound
    ({"tyre_envelope": 6.0}, ["--tyre-envelope", "6"],
     "--tyre-envelope 6 m is above 5 m (a tyre's contact length is well below a metre)"),
    ({"scenario": "touchdown", "sink": 10.0}, ["--scenario", "touchdown", "--sink", "10"],
     "--sink 10 m/s is above 9.15 m/s (three times the 10 ft/s limit descent velocity; a value in ft/s?)"),
    # a parsed value
    ({"threshold": ("PSA=abc",)}, ["--threshold", "PSA=abc"],
     ("--threshold 'PSA=abc': expected NAME=VALUE with NAME one of CGA, PSA, NGDLC, MGDLC, MGDLC_L and VALUE a "
      "positive number (m/s^2, or with a g suffix, for CGA and PSA; DLCs are dimensionless), e.g. PSA=0.3g")),
    ({"output_step": 0.0015}, ["--output-step", "0.0015"],
     "--output-step 0.0015 s must be a whole multiple of the 1 ms output interval"),
    ({"scenario": "cruise"}, ["--scenario", "cruise"],
     "unknown scenario 'cruise'; valid: taxi, takeoff, landing, touchdown"),
    # files
    ({"profile": "no-such-profile.txt"}, ["--profile", "no-such-profile.txt"],
     "--profile no-such-profile.txt: no such file"),
    ({"profile": "no-such-profile.txt", "highpass": -1.0}, ["--profile", "no-such-profile.txt", "--highpass", "-1"],
     "--highpass must be >= 0, got -1"),
    # the record and the memory it needs
    ({"duration": 5.0}, ["--duration", "5"],
     ("--duration 5 s leaves no statistics: the analysed record must hold one period of the band's lower edge "
      "(0.1 Hz: 10 s); the lead-in is run before it")),
    ({"duration": 1e6, "step": 1e-4}, ["--duration", "1000000", "--step", "0.0001"],
     re.compile(r"--duration 1e\+06 s at a 0\.1 ms step needs about [0-9.e+]+ GB of memory, above the limit of 8 GB; "
                r"split the run into shorter ones")),
    # the options run shares with other commands (declared in mbs.cli.options, checked by the same functions)
    ({"speed": -5.0}, ["--speed", "-5"], "--speed must be positive [km/h], got -5"),
    ({"speed": 900.0}, ["--speed", "900"], "--speed 900 km/h is above 500 km/h: give the ground speed in km/h"),
    ({"seed": -1}, ["--seed", "-1"], "--seed must be >= 0, got -1"),
    ({"pavement": "gravel"}, ["--pavement", "gravel"],
     re.compile(r"unknown pavement preset 'gravel'; valid: asphalt-china, .*, iso-h, flat")),
    ({"coherence": "partial"}, ["--coherence", "partial"],
     re.compile(r"unknown coherence model 'partial'; valid: (isotropic|full|independent)(, [a-z]+)+")),
    ({"engine": "abaqus"}, ["--engine", "abaqus"], "unknown engine 'abaqus'; valid: exudyn, fast"),
    # options of another mode
    ({"linear": True, "keep_gear_laws": True}, ["--linear", "--keep-gear-laws"],
     "--keep-gear-laws is about the nonlinear gear laws; --linear runs Table 2's linear gear"),
]


def _request(options: dict) -> R.RunRequest:
    return R.RunRequest(**options)


@pytest.mark.parametrize("options, argv, message", CASES, ids=[c[1][0] + "-" + str(i) for i, c in enumerate(CASES)])
def test_a_bad_input_reaches_the_user_from_the_library_in_the_cli_wording(options, argv, message, tmp_path, capsys,
                                                                          monkeypatch):
    import mbs.simulate

    def no_run(*a, **k):
        raise AssertionError("a run started before its inputs were checked")
    monkeypatch.setattr(mbs.simulate, "run", no_run)
    monkeypatch.chdir(tmp_path)
    with pytest.raises(R.RunInputError) as err:
        R.prepare_run(_request(options))
    text = str(err.value)
    assert (message.fullmatch(text) if isinstance(message, re.Pattern) else text == message)
    assert isinstance(err.value, InputError)
    assert main(["run", *argv, "--out", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err == f"taxisim: error: {text}\n"
    assert not (tmp_path / "out").exists()


def test_the_cli_request_is_the_parsed_options():
    """Every field of RunRequest is a ``taxisim run`` option (its argparse name) with the same default."""
    from mbs.cli import build_parser

    args = build_parser(["run"]).parse_args(["run"])
    req = R.RunRequest.from_options(args)
    assert req == R.RunRequest()  # the command's defaults are the library's


def test_the_aircraft_is_taken_as_a_loaded_object_at_any_mass_case():
    """A takeoff given the aircraft loaded at the taxi mass runs at the file's takeoff mass (SPEC section 9)."""
    taxi = load_aircraft("b737-800", "taxi")
    prep = R.prepare_run(R.RunRequest(scenario="takeoff", engine="fast", duration=10.0, aircraft=taxi))
    assert prep.aircraft == load_aircraft("b737-800", "takeoff")
    assert prep.aircraft.Ms == taxi.mass_cases["takeoff"] != taxi.Ms


def test_a_single_run_from_the_library_matches_the_command(tmp_path):
    """single_run gives the numbers the command writes (the same orchestration: one code path)."""
    import json

    req = R.RunRequest(engine="fast", duration=10.0, pavement="asphalt-china", seed=3)
    out = R.single_run(req)
    assert main(["run", "--engine", "fast", "--duration", "10", "--seed", "3", "--no-plots",
                 "--out", str(tmp_path / "o")]) == 0
    written = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert written["rms"] == pytest.approx(out.summary["rms"], rel=0, abs=0)
    assert written["analysed"] == out.summary["analysed"] == "100 km/h for 10 s"
