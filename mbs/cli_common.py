"""Shared pieces of the taxisim command line: error types, exit codes, atomic output folders."""
from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np


class UsageError(Exception):
    """Bad input from the user: the CLI prints the message on one line and exits with status 2."""


class RunFailure(Exception):
    """A run that started but could not finish (solver failure): exit status 1."""


@contextlib.contextmanager
def atomic_output(out_dir: str | Path):
    """Yield a temporary folder next to ``out_dir``; it replaces ``out_dir`` only if the block succeeds.

    The output folder holds either a complete result or is left as it was: a failed run writes nothing.
    """
    out = Path(out_dir)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if out.exists():
        old = out.parent / f".{out.name}.old-{os.getpid()}"
        os.replace(out, old)
        os.replace(tmp, out)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(tmp, out)


def write_json(path: Path, data) -> None:
    def default(o):
        if isinstance(o, np.ndarray):
            return o.tolist()
        if isinstance(o, np.generic):
            return o.item()
        raise TypeError(f"not JSON serialisable: {type(o)}")
    Path(path).write_text(json.dumps(data, indent=2, default=default) + "\n")


def write_csv(path: Path, columns: dict, header_comment: str | None = None) -> None:
    """Write equal-length 1-D arrays as CSV columns (first key first), full float precision."""
    names = list(columns)
    data = np.column_stack([np.asarray(columns[k], dtype=float) for k in names])
    comments = "" if header_comment is None else "".join(f"# {line}\n" for line in header_comment.splitlines())
    np.savetxt(path, data, delimiter=",", header=comments + ",".join(names), comments="", fmt="%.10g")


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise UsageError(f"expected a number, got {text!r}") from None
    if not np.isfinite(value) or value <= 0:
        raise UsageError(f"expected a positive number, got {text!r}")
    return value


def choice(value: str, valid, what: str) -> str:
    """Check a named option, listing the valid names in the error."""
    if value not in valid:
        raise UsageError(f"unknown {what} {value!r}; valid: {', '.join(valid)}")
    return value
