"""The ``taxisim`` command line: one subcommand per module of this package, registered below.

Exit status (SPEC section 14): 0 success; 2 bad input (:class:`profiles.errors.InputError`, one line, no
traceback); 1 a run that failed (solver) or an internal error (one line; ``--debug`` shows the traceback);
130 interrupted (SIGINT, Ctrl-C), 143 terminated (SIGTERM): every process of the command ends, nothing
partial is left (:mod:`psd_reference.processes`).
"""
from __future__ import annotations

import argparse
import atexit
import importlib
import os
import sys
import warnings

from profiles.errors import InputError
from psd_reference.processes import exit_status, handle_signals, interrupt_text, interrupt_wins

from .common import RunFailure

#: the commands: name -> (module providing ``register(subparsers)``, which sets ``func(args) -> int`` on its
#: parser; the one-line help that ``taxisim --help`` lists, without importing the module's dependencies)
COMMANDS = {
    "pem": ("mbs.cli.pem", "response PSDs at constant speed by the pseudo-excitation method"),
    "calibrate": ("mbs.cli.calibrate", "recompute the nonlinear gear coefficients (SPEC section 5)"),
    "profile": ("mbs.cli.profile", "synthesise profiles; PSD, model fit and IRI of a profile"),
    "run": ("mbs.cli.run", "time-domain run of the nonlinear aircraft (taxi, takeoff, landing)"),
    "validate": ("mbs.cli.validate", "check the Exudyn model against the PEM reference (report + summary)"),
    "mc": ("mbs.cli.mc", "Monte Carlo over structural parameters (PEM, or nonlinear Exudyn runs)"),
    "nonstationary": ("mbs.cli.nonstationary", "takeoff/landing evolutionary PSDs (frozen-speed PEM), optionally "
                                               "checked against an ensemble of time-domain runs"),
    "assess": ("mbs.cli.assess", "runway assessment: indices and aircraft replays per section"),
    "drop": ("mbs.cli.drop", "drop test of one landing gear onto a platen: loads, stroke, energy, efficiency "
                             "(SPEC section 17)"),
    "loads": ("mbs.cli.loads", "design load envelope over a matrix of speeds, masses, surfaces and scenarios; "
                               "the tuned 1-cosine bump per speed (loads sweep)"),
    "reproduce": ("mbs.cli.reproduce", "reproduce Hou et al. (2023): its figures beside the nonlinear model, "
                                       "every stated finding checked (report + CSV)"),
}


def command_help(name: str) -> str:
    """The one-line help of command ``name`` (its module's parser uses it too)."""
    return COMMANDS[name][1]


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own errors: one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser(argv=None) -> argparse.ArgumentParser:
    """The ``taxisim`` parser. Given the command line ``argv``, only the command it names is built in full
    (its module registers its options and imports their defaults); the others are listed with their help,
    so that ``taxisim --help`` and any reply about one command wait for nothing else. ``argv=None``: every
    command in full (for inspection)."""
    parser = _Parser(prog="taxisim", description="Aircraft vibration on rough runways.")
    parser.add_argument("--debug", action="store_true", help="show the traceback of an internal error")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    chosen = None if argv is None else next((a for a in argv if not a.startswith("-")), "")
    for name, (module, help_text) in COMMANDS.items():
        if chosen is None or name == chosen:
            importlib.import_module(module).register(sub)
        else:
            sub.add_parser(name, help=help_text)
    return parser


def _show_warning(message, category, filename, lineno, file=None, line=None):
    """Library warnings as one clean line (no source line, no file name of ours)."""
    print(f"taxisim: warning: {message}", file=sys.stderr if file is None else file)


def _error_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def main(argv=None) -> int:
    """Run ``taxisim ARGV`` (default ``sys.argv[1:]``); returns the exit status.

    SIGINT and SIGTERM raise (:func:`psd_reference.processes.handle_signals`) before anything heavy is
    imported, so that a signal at any time, the imports included, gives one line and exit status 130
    (SIGINT) or 143 (SIGTERM); the clean-up of whatever was running happens on the way out.
    """
    with handle_signals():
        try:
            return _main(argv)
        except KeyboardInterrupt as exc:  # while starting (imports, parsing), before a command ran
            print(f"taxisim: {interrupt_text(exc)}; nothing written", file=sys.stderr)
            return exit_status(exc)


def _main(argv) -> int:
    with interrupt_wins():
        argv = sys.argv[1:] if argv is None else list(argv)
        parser = build_parser(argv)
        args = parser.parse_args(argv)  # --help exits here: `taxisim --help` imports no option module
        from .options import check_options
    old_show = warnings.showwarning
    warnings.showwarning = _show_warning
    try:
        with interrupt_wins():
            check_options(args)
            return int(args.func(args) or 0)
    except InputError as exc:
        print(f"taxisim: error: {_error_line(exc)}", file=sys.stderr)
        return 2
    except RunFailure as exc:
        print(f"taxisim: run failed: {_error_line(exc)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:  # SIGINT, or SIGTERM (Terminated)
        print(f"taxisim: {interrupt_text(exc)}; nothing written", file=sys.stderr)
        return exit_status(exc)
    except OSError as exc:  # the machine, not the input: a full disk, a vanished folder
        where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        print(f"taxisim: failed: {exc.strerror or _error_line(exc)}{where}; nothing written", file=sys.stderr)
        return 1
    except MemoryError:
        print("taxisim: error: out of memory; reduce the problem size (duration, resolution, length)",
              file=sys.stderr)
        return 1
    except Exception as exc:  # an internal error: say so in one line, never as "bad input"
        if args.debug:
            raise
        print(f"taxisim: internal error: {type(exc).__name__}: {_error_line(exc)} "
              "(rerun with taxisim --debug ... for the traceback, and please report it)", file=sys.stderr)
        return 1
    finally:
        warnings.showwarning = old_show


def console() -> None:
    """The ``taxisim`` script and ``python -m mbs.cli``: :func:`main`, then its status as the exit status.

    After an interrupt the process ends with ``os._exit`` once the exit functions ran and the streams are
    flushed: CPython marks a KeyboardInterrupt that left any nested ``PyRun_*`` call (numpy's import runs
    one) as unhandled, even when :func:`main` caught it, and its finalisation then kills the process with
    SIGINT (a status of -2 instead of 130).
    """
    status = main()
    if status in (128 + 2, 128 + 15):
        atexit._run_exitfuncs()
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
        os._exit(status)
    sys.exit(status)


if __name__ == "__main__":
    console()
