"""Shared pieces of the taxisim command line: the exit-status exceptions and input checks.

Exit status (SPEC section 14): 0 done; 2 bad input (:class:`profiles.errors.InputError` and its
subclasses, one line); 1 a computation that failed (:class:`RunFailure`, or an internal error, one line,
the traceback with ``--debug``); 130 interrupted.
"""
from __future__ import annotations

import contextlib

from profiles import errors as checks
from profiles.errors import InputError


class UsageError(InputError):
    """Bad input from the user on the command line: one line, exit status 2."""


class RunFailure(Exception):
    """A run that started but could not finish (solver failure): exit status 1."""


@contextlib.contextmanager
def resumable_study_errors(same: str, failure, kept: str, path):
    """A resumable study's errors as the command reports them (``mc --nonlinear``, ``loads``): another study
    in the results file (rerun with the ``same`` inputs to resume) and an unreadable results file are bad
    input; a ``failure`` of one run is a failed run whose finished ``kept`` stay in ``path``."""
    from ..studies.runner import ResultsFileError, StudyMismatch

    try:
        yield
    except StudyMismatch as exc:
        raise UsageError(f"{exc} (or rerun with the same {same} to resume)") from None
    except ResultsFileError as exc:
        raise UsageError(f"{exc}; repair or delete the file") from None
    except failure as exc:
        raise RunFailure(f"{exc}; finished {kept} are kept in {path}") from None


def choice(value: str, valid, what: str) -> str:
    """Check a named option, listing the valid names in the error (:func:`profiles.errors.choice`)."""
    return checks.choice(value, valid, what, error=UsageError)


def positive(value, flag: str, unit: str = "", allow_zero: bool = False):
    """Check that ``value`` (None passes) is a finite positive number (:func:`profiles.errors.positive`)."""
    return checks.positive(value, flag, unit, allow_zero, error=UsageError)


def at_most(value, flag: str, limit: float, unit: str, why: str):
    """Check an upper plausibility bound (None passes), saying why (:func:`profiles.errors.at_most`)."""
    return checks.at_most(value, flag, limit, unit, why, error=UsageError)


def load_aircraft_arg(name_or_path, mass_case: str = "taxi"):
    """Load the ``--aircraft`` of a command (a ParameterError names file and field: exit 2)."""
    from psd_reference.aircraft import load_aircraft

    return load_aircraft(name_or_path, mass_case)
