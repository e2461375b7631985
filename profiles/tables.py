"""The one reader of taxisim's delimited text tables: measured profiles (:func:`profiles.profile_io.read_delimited`),
bump criteria (:func:`profiles.indices.read_bump_criteria`) and speed histories
(:func:`mbs.scenarios.read_speed_history`) all go through :func:`read_columns`.

One set of rules for every table:

- encoding: UTF-8 (with or without a byte-order mark), else Latin-1 (a degree sign in a comment); a binary
  file (not UTF-8, NUL bytes in its first 4 KiB) or an unreadable one is refused naming the file and what was
  expected (:func:`read_text_lines`), never a UnicodeDecodeError;
- blank lines and lines starting with ``#``, ``%`` or ``//`` are skipped (:data:`COMMENT_PREFIXES`);
- the delimiter is detected from the first non-comment line (comma, tab, semicolon, else whitespace) unless
  given; ``"any"`` splits on commas, semicolons, tabs and spaces alike (the two-column tables, whose files
  mix them);
- the first non-comment line is the column header if one of its fields is not a number;
- every error names the file, the line, the column (number and name) and what was expected:
  ``FILE, line 5, column 2 ('H [m]'): expected a finite number, got 'inf'``.

References
----------
SPEC.md section 11 (speed histories), section 16 (bump criteria), section 6 (measured profiles).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import InputError

#: a line starting with one of these (after blanks) is a comment
COMMENT_PREFIXES = ("#", "%", "//")
#: tokens read as a missing value (case-insensitive; where a table allows them)
MISSING = frozenset({"", "nan", "na", "n/a", "null", "none", "-"})
#: delimiter value that splits on commas, semicolons, tabs and spaces alike
ANY_DELIMITER = "any"
#: delimiter value that splits on runs of whitespace (None means: detect)
WHITESPACE = "whitespace"


def read_text_lines(path, what: str = "a text table", error=InputError) -> list[str]:
    """The lines of a text file: UTF-8 (with or without a byte-order mark), else Latin-1.

    A file that cannot be read, or a binary one (not UTF-8, with NUL bytes), raises ``error`` naming the
    file and ``what`` was expected; never a UnicodeDecodeError.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise error(f"{path}: cannot read file ({exc.strerror or exc})") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        if b"\x00" in raw[:4096]:
            raise error(f"{path}: binary file; expected {what}") from None
        text = raw.decode("latin-1")
    return text.splitlines()


def is_comment(line: str) -> bool:
    """Whether a line is a comment (:data:`COMMENT_PREFIXES`)."""
    return line.lstrip().startswith(COMMENT_PREFIXES)


def detect_delimiter(line: str) -> str | None:
    """The delimiter of a line: comma, tab or semicolon, else None (whitespace)."""
    for d in (",", "\t", ";"):
        if d in line:
            return d
    return None


def split_fields(line: str, delimiter: str | None) -> list[str]:
    """The fields of a line: on ``delimiter`` (stripped), on whitespace (None), or on any of
    comma, semicolon, tab and space (:data:`ANY_DELIMITER`)."""
    if delimiter == ANY_DELIMITER:
        return line.replace(",", " ").replace(";", " ").split()
    if delimiter is None:
        return line.split()
    return [f.strip() for f in line.split(delimiter)]


def merge_unit_tokens(fields: list[str]) -> list[str]:
    """Whitespace-split header: ``station [m] z (mm)`` -> ``['station [m]', 'z (mm)']``.

    A token opening with a bracket belongs to the name before it; a number never starts with one, so data
    lines are unchanged.
    """
    out = []
    for f in fields:
        if out and f and f[0] in "[(":
            out[-1] = f"{out[-1]} {f}"
        else:
            out.append(f)
    return out


def parse_number(token: str):
    """float (possibly infinite: the caller names it), or None for a missing value; ValueError for text."""
    t = token.strip()
    if t.lower() in MISSING:
        return None
    v = float(t)
    return None if math.isnan(v) else v


@dataclass(frozen=True)
class Table:
    """The numbers of a delimited table.

    Attributes
    ----------
    path : str
    values : ndarray (nrows, ncols)
        NaN for a missing value (only where the read allowed them).
    lines : tuple of int
        1-based file line of each row.
    names : tuple of str
        Column names: the header's, else the defaults given to :func:`read_columns`.
    header_line : int or None
    columns : tuple of int or None
        0-based file columns read (None: all, in order).
    """

    path: str
    values: np.ndarray
    lines: tuple
    names: tuple
    header_line: int | None
    columns: tuple | None

    def where(self, row: int, col: int) -> str:
        """``FILE, line L, column C ('name')`` of a row and column of :attr:`values` (error messages)."""
        column = (col if self.columns is None else self.columns[col]) + 1
        return f"{self.path}, line {self.lines[row]}, column {column} ({self.names[col]!r})"


def read_columns(path, names, *, what: str, error=InputError, delimiter: str | None = None, columns=None,
                 fixed: bool = True, allow_missing=(), description: str | None = None,
                 delimiter_text: str | None = None) -> Table:
    """Read a delimited table of numbers (module docstring for the rules).

    Parameters
    ----------
    path : path-like
    names : sequence of str
        Default column names (used when the file has no header); with ``fixed`` their number is the
        number of columns every line must have.
    what : str
        What the file should be, for the binary-file message ("a text table of bump criteria, ...").
    error : exception class
        Raised with the one-line message (an :class:`~profiles.errors.InputError` subclass).
    delimiter : {",", ";", "\\t", "whitespace", "any"}, optional
        None: detected from the first non-comment line (whitespace when it holds none of ``, \\t ;``).
    columns : sequence of int, optional
        0-based file columns to read from wider lines (the others are not read).
    fixed : bool
        Every line has ``len(names)`` columns; else the first line fixes the count (at least 2 without
        ``columns``), extra names being ``names[-1]`` numbered.
    allow_missing : container of int
        Column positions (of the columns read) where a missing value is allowed (read as NaN).
    description : str, optional
        What the columns hold, for the column-count messages (default: the names).
    delimiter_text : str, optional
        The delimiter as the user gave it, for the messages (default: ``delimiter``).

    Returns
    -------
    Table
        Raises ``error`` for a wrong column count, text or an infinite value in a number field, a missing
        value where none is allowed (file, line, column and name, what was expected, what was found).
    """
    names = list(names)
    description = description or ", ".join(names)
    auto = delimiter is None
    delim = None if delimiter == WHITESPACE else delimiter
    cols = None if columns is None else tuple(int(c) for c in columns)
    lines = read_text_lines(path, what, error)
    header = header_line = ncol = None
    rows, linenos = [], []
    for i, line in enumerate(lines, start=1):
        if not line.strip() or is_comment(line):
            continue
        if ncol is None and auto:
            delim = detect_delimiter(line)
        fields = split_fields(line, delim)
        if ncol is None:
            if delim in (None, ANY_DELIMITER):
                fields = merge_unit_tokens(fields)
            ncol = len(fields)
            if cols is None:
                if fixed and ncol != len(names):
                    raise error(f"{path}, line {i}: expected {len(names)} columns ({description}), found {ncol}")
                if not fixed and ncol < 2:
                    given = "" if auto else f" with delimiter {delimiter_text or delimiter!r}"
                    raise error(f"{path}, line {i}: expected at least 2 columns ({description}){given}, "
                                f"found {ncol}")
            selected = _select(fields, cols, path, i, error)
            try:
                [parse_number(f) for f in selected]
            except ValueError:
                header, header_line = selected, i
                continue
        if cols is None and len(fields) != ncol:
            raise error(f"{path}, line {i}: expected {ncol} columns ({description}), found {len(fields)}")
        row = []
        selected = _select(fields, cols, path, i, error)
        names_now = header or (names if fixed else _numbered(names, len(selected)))
        for k, f in enumerate(selected):
            column = (k if cols is None else cols[k]) + 1
            where = f"{path}, line {i}, column {column} ({names_now[k]!r})"
            try:
                v = parse_number(f)
            except ValueError:
                raise error(f"{where}: expected a number, got {f!r}") from None
            if v is None and k not in allow_missing:
                raise error(f"{where}: expected a finite number, got {'a missing value' if not f.strip() else repr(f)}")
            if v is not None and math.isinf(v):
                raise error(f"{where}: expected a finite number, got {f!r}")
            row.append(np.nan if v is None else v)
        rows.append(row)
        linenos.append(i)
    width = len(names) if fixed else (len(cols) if cols is not None else (ncol or 0))
    final = header or (names if fixed else _numbered(names, width))
    values = np.array(rows, dtype=float) if rows else np.empty((0, width))
    return Table(path=str(path), values=values, lines=tuple(linenos), names=tuple(final), header_line=header_line,
                 columns=cols)


def read_two_columns(path, names, *, what: str, error=InputError, min_rows: int = 2) -> Table:
    """A two-column table of numbers (``names``: the two columns with units), at least ``min_rows`` rows,
    delimited by any mix of commas, semicolons, tabs and spaces (:func:`read_columns`)."""
    table = read_columns(path, names, what=what, error=error, delimiter=ANY_DELIMITER)
    if len(table.lines) < min_rows:
        raise error(f"{path}: expected at least {min_rows} data lines ({', '.join(names)}), found {len(table.lines)}")
    return table


def _numbered(names, n: int) -> list:
    """``names`` extended to ``n`` by numbering the last: distance, elevation1, elevation2, ..."""
    first, rest = names[:-1], names[-1]
    return list(first) + [f"{rest}{j}" for j in range(1, n - len(first) + 1)]


def _select(fields: list[str], cols, path, lineno, error) -> list[str]:
    if cols is None:
        return fields
    n = len(fields)
    bad = [c for c in cols if c >= n]
    if bad:
        raise error(f"{path}, line {lineno}: column index {bad[0]} is out of range (columns "
                    f"{tuple(cols)}, 0-based): the line has {n} column{'s' * (n != 1)}")
    return [fields[c] for c in cols]
