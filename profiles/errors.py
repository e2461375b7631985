"""The project's bad-input exception: every layer raises it (or a subclass) for input a user can fix.

It lives in the lowest layer (``profiles``) so that ``psd_reference`` and ``mbs`` can derive from it
without breaking the import direction. The command line maps exactly this class (and its subclasses) to
exit status 2 with a one-line message; any other exception is an internal error (exit 1, traceback with
``--debug``). It is a ``ValueError``, so callers that catch ``ValueError`` keep working.

Subclasses: ``profiles.profile_io.ProfileFormatError`` and ``ProfileLengthError``,
``ProfileUnitError``, ``psd_reference.aircraft.ParameterError``, ``mbs.excitation.ProfileTooShortError``,
``mbs.studies.montecarlo.StudyMismatch`` and ``ResultsFileError``, ``mbs.studies.run.RunInputError``,
``mbs.studies.assess.AssessInputError``, ``mbs.cli.common.UsageError``.

:func:`positive_number` is the one parse-and-check of a positive parameter given in Python. :func:`positive`,
:func:`at_most`, :func:`choice`, :func:`speed_kmh` and :func:`seed` are the checks worded for a named option (``--duration must be positive
[s], got -1``): the command line (``mbs.cli.common``, raising its ``UsageError``) and the libraries that take
the command line's inputs (``mbs.studies.run``) share them, so a check has one wording wherever it is made.
"""
from __future__ import annotations

import math


class InputError(ValueError):
    """Bad input (an option, a file, a parameter value): the message says what was given and expected."""


def positive_number(value, name: str, what: str = "a positive number", error: type = InputError) -> float:
    """``value`` as a finite float > 0, else ``error("{name}: expected {what}, got {value!r}")``.

    Parameters
    ----------
    value : object
        What the caller was given (a number or anything ``float`` accepts).
    name : str
        The parameter, first word of the message.
    what : str
        What was expected, e.g. "a positive length [m]".
    error : type
        The :class:`InputError` subclass to raise.
    """
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    if not math.isfinite(v) or v <= 0:
        raise error(f"{name}: expected {what}, got {value!r}")
    return v


def choice(value: str, valid, what: str, error: type = InputError) -> str:
    """Check a named option, listing the valid names in the error."""
    if value not in valid:
        raise error(f"unknown {what} {value!r}; valid: {', '.join(valid)}")
    return value


def positive(value, flag: str, unit: str = "", allow_zero: bool = False, error: type = InputError):
    """Check that ``value`` (None passes) is a finite positive number; the one wording of every such check."""
    if value is None:
        return value
    if not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        need = "non-negative" if allow_zero else "positive"
        unit_text = f" [{unit}]" if unit else ""
        raise error(f"{flag} must be {need}{unit_text}, got {value:g}")
    return value


def at_most(value, flag: str, limit: float, unit: str, why: str, error: type = InputError):
    """Check an upper plausibility bound (None passes), saying why the bound is there."""
    if value is not None and value > limit:
        raise error(f"{flag} {value:g} {unit} is above {limit:g} {unit} ({why})")
    return value


def speed_kmh(value, flag: str, limit: float, error: type = InputError):
    """Check a ground speed [km/h] (None passes): positive and at most ``limit``, the likely unit mistake named."""
    positive(value, flag, "km/h", error=error)
    if value is not None and value > limit:
        raise error(f"{flag} {value:g} km/h is above {limit:g} km/h: give the ground speed in km/h")
    return value


def seed(value, flag: str = "--seed", error: type = InputError):
    """Check a random seed (None passes): a whole number >= 0."""
    if value is not None and value < 0:
        raise error(f"{flag} must be >= 0, got {value}")
    return value

