"""The command-line options shared by several commands: each declared once, checked with one wording.

Every ``add_*`` declares one option on a parser and registers its check; :func:`check_options` runs the
checks of a parsed command before its handler (``mbs.cli.main`` does this), so every command refuses a
bad value with the same one-line message. Defaults are imported from the module that owns them.
"""
from __future__ import annotations

import argparse
import sys

from profiles import errors as checks
from profiles.coherence import COHERENCE_KINDS
from profiles.preprocess import spike_note
from profiles.profile_io import MAX_GAP_M, UNITS_M, reading_options
from profiles.psd_models import DEFAULT_PRESET, preset_names
from psd_reference.aircraft import DEFAULT_AIRCRAFT, MASS_CASES
from psd_reference.pem import DEFAULT_BAND_HZ, DEFAULT_DF_HZ, MAX_SPEED_KMH, REFERENCE_SPEED_KMH, frequency_grid

from .common import UsageError, choice
from .output import check_out_folder

__all__ = ["MAX_SPEED_KMH"]  # the bound of every --speed (psd_reference.pem), re-exported for the commands


def _register(p, check) -> None:
    checks = p.get_default("_checks") or []
    p.set_defaults(_checks=[*checks, check])


def check_options(args) -> None:
    """Run the checks the ``add_*`` functions registered for this command (UsageError on a bad value)."""
    for check in getattr(args, "_checks", None) or ():
        check(args)


class _DeprecatedSpelling(argparse.Action):
    """An old spelling of a renamed option: sets the new option's value and says, in one line on stderr,
    which option replaces it and in which unit."""

    def __init__(self, option_strings, dest, new: str = "", meaning: str = "", **kwargs):
        super().__init__(option_strings, dest, **kwargs)
        self.new, self.meaning = new, meaning

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"taxisim: warning: {option_string} is deprecated; use {self.new} ({self.meaning})", file=sys.stderr)
        setattr(namespace, self.dest, values)


def add_renamed(p, new: str, old: str, meaning: str, **kwargs) -> None:
    """Option ``new`` (``kwargs`` as for ``add_argument``), and ``old``, the spelling it replaces, still
    accepted with a one-line deprecation warning naming ``new`` and its ``meaning`` with the unit
    (``"the Welch segment length in seconds"``); ``old`` is hidden from the help. Issue 21: ``--segment``
    meant seconds in ``run`` and metres, of two different things, in ``assess`` and ``profile``."""
    dest = new.lstrip("-").replace("-", "_")
    p.add_argument(new, dest=dest, **kwargs)
    p.add_argument(old, dest=dest, type=kwargs.get("type"), metavar=kwargs.get("metavar"), default=argparse.SUPPRESS,
                   action=_DeprecatedSpelling, new=new, meaning=meaning, help=argparse.SUPPRESS)


def add_aircraft(p, help_extra: str = "") -> None:
    p.add_argument("--aircraft", default=DEFAULT_AIRCRAFT,
                   help=f"built-in name or TOML file (default {DEFAULT_AIRCRAFT}){help_extra}")


def add_mass(p) -> None:
    p.add_argument("--mass", default="taxi", help=f"mass case: {', '.join(MASS_CASES)} (default taxi)")
    _register(p, lambda a: choice(a.mass, MASS_CASES, "mass case"))


def add_pavement(p, default: str | None = DEFAULT_PRESET, extra: tuple = (), extra_help: str = "") -> None:
    """``--pavement``; ``default=None`` leaves it None when not given (the command resolves the default);
    ``extra``: names a command accepts besides the roughness presets (``run``'s ``flat``)."""
    p.add_argument("--pavement", default=default,
                   help=f"roughness preset (default {DEFAULT_PRESET}): {', '.join((*preset_names(), *extra))}"
                        + extra_help)
    _register(p, lambda a: a.pavement is None or choice(a.pavement, (*preset_names(), *extra), "pavement preset"))


def add_coherence(p, default: str | None = "isotropic") -> None:
    p.add_argument("--coherence", default=default,
                   help="track coherence: " + ", ".join(COHERENCE_KINDS) + " (default isotropic)")
    _register(p, lambda a: a.coherence is None or choice(a.coherence, COHERENCE_KINDS, "coherence model"))


def _check_speed(value, flag="--speed"):
    checks.speed_kmh(value, flag, MAX_SPEED_KMH, error=UsageError)


def add_speed(p, default: float | None = REFERENCE_SPEED_KMH, help_text: str | None = None) -> None:
    p.add_argument("--speed", type=float, default=default,
                   help=help_text or f"speed [km/h] (default {default:g})")
    _register(p, lambda a: _check_speed(a.speed))


def add_band(p) -> None:
    p.add_argument("--band", nargs=2, type=float, default=DEFAULT_BAND_HZ, metavar=("FMIN", "FMAX"),
                   help=f"frequency band [Hz] (default {DEFAULT_BAND_HZ[0]:g} {DEFAULT_BAND_HZ[1]:g})")
    p.add_argument("--df", type=float, default=DEFAULT_DF_HZ, help=f"frequency step [Hz] (default {DEFAULT_DF_HZ:g})")

    def check(a):
        a.band = tuple(a.band)
        frequency_grid(a.band, a.df)  # InputError naming band or df
    _register(p, check)


def add_seed(p, default: int | None, help_text: str) -> None:
    p.add_argument("--seed", type=int, default=default, help=help_text)

    _register(p, lambda a: checks.seed(a.seed, error=UsageError))


def add_workers(p, default: int) -> None:
    p.add_argument("--workers", type=int, default=default, help=f"worker processes (default {default})")

    def check(a):
        if a.workers < 1:
            raise UsageError(f"--workers must be at least 1, got {a.workers}")
    _register(p, check)


def add_engine(p, default: str, extra: tuple = (), help_text: str | None = None) -> None:
    """``--engine``: the time-domain engine (SPEC section 12), ``extra`` engines where a command has more
    (``help_text``: the command's own help for them)."""
    p.add_argument("--engine", default=default,
                   help=help_text or f"time-domain engine: exudyn (the multibody model of record) or fast (compiled, "
                        f"the same equations, ~100x faster){''.join(', ' + e for e in extra)} (default {default})")

    def check(a):
        from ..simulate import ENGINES  # when checked, not when declared: the parser starts without it

        choice(a.engine, (*ENGINES, *extra), "engine")
    _register(p, check)


def add_out(p, default: str | None, keep: tuple = ()) -> None:
    """``--out`` (a folder) and ``--force`` (write beside files taxisim did not write, never replacing them).

    The folder is checked with the other options, before the command computes anything (``keep``: files
    the command maintains there itself, as :func:`mbs.cli.output.safe_output`).
    """
    if default is None:
        p.add_argument("--out", required=True, help="output folder")
    else:
        p.add_argument("--out", default=default, help=f"output folder (default {default})")
    p.add_argument("--force", action="store_true",
                   help="write into a folder that holds files taxisim did not write (they are kept; "
                        "only taxisim's own files are replaced)")
    _register(p, lambda a: check_out_folder(a.out, a.force, keep=keep))


def add_profile_reading(p, survey: bool = False) -> None:
    """How a measured profile file is read (the same options for every command that reads one).

    ``survey``: the command reads a survey's lines (``assess``), so ``--columns`` takes any number of
    elevation columns (one line each); otherwise 1 or 3 (one track for every wheel, or nose, right, left).
    """
    units = list(UNITS_M)
    p.add_argument("--units", choices=units,
                   help="unit of both distance and elevation (a header naming units is honoured; "
                        "ERD: from its header)")
    p.add_argument("--distance-units", choices=units, help="unit of the distance column")
    p.add_argument("--elevation-units", choices=units, help="unit of the elevation columns")
    p.add_argument("--fill", choices=["interpolate"],
                   help=f"fill missing elevations, and bridge gaps in the stations longer than {MAX_GAP_M:g} m "
                        f"(refused without it), by linear interpolation")
    p.add_argument("--despike", action="store_true",
                   help="replace isolated spikes by interpolation, before the plausibility checks and any "
                        "preprocessing (each spike is named)")
    p.add_argument("--delimiter", default=None,
                   help="column delimiter of a text profile (default: comma, semicolon, tab or spaces, detected)")
    p.add_argument("--columns", default=None, metavar="D,E1[,E2,...]" if survey else "D,E1[,E2,E3]",
                   help="0-based column numbers of the distance and elevation columns (default: all, in order)")
    counts = "at least 1" if survey else "1 or 3"

    def check(a):
        if a.columns is not None:
            try:
                cols = [int(c) for c in a.columns.split(",")]
            except ValueError:
                raise UsageError(f"--columns: expected comma-separated column numbers, got {a.columns!r}") from None
            if (len(cols) < 2 or (not survey and len(cols) not in (2, 4)) or min(cols) < 0
                    or len(set(cols)) != len(cols)):
                raise UsageError(f"--columns: expected distance and {counts} elevation columns (distinct, >= 0), "
                                 f"got {a.columns!r}")
            a.columns = tuple(cols)
    _register(p, check)


def read_profile_arg(args, path):
    """Read a command's profile file with its reading options; the spikes ``--despike`` replaced are named
    on the console (before the plausibility checks, which judge the despiked profile)."""
    from profiles.profile_io import read_profile

    prof = read_profile(path, **reading_options(args))
    if args.despike:
        print(spike_note(path, prof.provenance), flush=True)
    return prof
