"""Writing a command's results: never lose a user's file, never leave a result half-written.

Every output folder that taxisim writes holds a manifest, ``taxisim-manifest.json``, naming the command and
every file it wrote with its size and SHA-256. A command replaces only such files (SPEC section 14):

- a new or empty folder is used as it is;
- a folder holding a previous taxisim result (every file listed in its manifest, unchanged) is replaced:
  the old result's files are removed, the new ones moved in;
- a folder holding anything else (a file not in the manifest, a listed file that was changed since, or no
  manifest at all) is refused with exit 2 and a message saying how to proceed; ``--force`` then writes the
  new result beside the other files, replacing taxisim's own files only; a file of the user's is never
  deleted or overwritten, even with ``--force`` (a name clash is refused);
- a path that is a file is refused.

The result is written into a hidden staging folder inside the output folder and moved in file by file
once the command has finished (undone if a move fails), so a failed or interrupted run leaves the folder
as it was. Folders and files are created with the user's umask (``os.mkdir`` and ``open``, not
``tempfile``, whose 0700/0600 modes would hide results from colleagues on a shared server).
"""
from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import time
from pathlib import Path

import numpy as np

from .common import UsageError

MANIFEST = "taxisim-manifest.json"
_STAGING_PREFIX = ".taxisim-staging-"


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def read_manifest(folder: Path) -> dict | None:
    """The manifest of a taxisim result folder, or None (no manifest, or not one of taxisim's)."""
    path = Path(folder) / MANIFEST
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    if not isinstance(data, dict) or data.get("format") != "taxisim-manifest" or not isinstance(
            data.get("files"), dict):
        return None
    return data


def _maintained(manifest: dict | None) -> set:
    """Names the manifest records as maintained by a command itself (e.g. a resumable study's samples)."""
    names = manifest.get("maintained") if manifest else None
    return {n for n in names if isinstance(n, str)} if isinstance(names, list) else set()


def _write_manifest(out: Path, command: str, files: dict, maintained) -> None:
    """Write the manifest whole (a temporary file renamed over it: an interrupt never leaves half of one)."""
    tmp = out / f"{_STAGING_PREFIX}manifest-{os.getpid()}"
    write_json(tmp, {"format": "taxisim-manifest", "version": 1, "command": command,
                     "written_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                     "files": files, "maintained": sorted(maintained)})
    os.replace(tmp, out / MANIFEST)


def _foreign_files(folder: Path, manifest: dict | None, keep: tuple = ()) -> list:
    """Names in ``folder`` that taxisim did not write (or that were changed since it wrote them).

    ``keep``: files a command maintains itself (growing as it works): not checked when the manifest lists
    them, among its files or as ``maintained`` (a study that has not finished yet has written the name,
    not a final digest). A file the manifest lists as ``maintained`` is taxisim's for every command.
    """
    listed = manifest["files"] if manifest else {}
    maintained = _maintained(manifest)
    foreign = []
    for entry in sorted(os.listdir(folder)):
        if entry == MANIFEST and manifest is not None:
            continue
        if entry.startswith(_STAGING_PREFIX):
            continue  # a staging folder left by a process that was killed: ours
        p = folder / entry
        info = listed.get(entry)
        if p.is_file() and (entry in maintained or (info is not None and entry in keep)):
            continue
        if info is None or not p.is_file() or p.stat().st_size != info.get("size") or _sha256(p) != info.get(
                "sha256"):
            foreign.append(entry)
    return foreign


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _check_target(out: Path, force: bool, flag: str, keep: tuple = ()) -> tuple:
    """(manifest of the previous result or None, names of foreign files kept) for ``out``; refuse if unsafe."""
    if out.exists() and not out.is_dir():
        raise UsageError(f"{flag} {out} is a file, not a folder: give a folder name (a new one, or one that "
                         "holds a previous taxisim result)")
    if not out.exists():
        return None, []
    manifest = read_manifest(out)
    foreign = _foreign_files(out, manifest, keep)
    if foreign and not force:
        shown = ", ".join(foreign[:3]) + (f" and {len(foreign) - 3} more" if len(foreign) > 3 else "")
        raise UsageError(f"{flag} {out} holds files taxisim did not write ({shown}); choose a new folder, "
                         "or add --force to write beside them (taxisim replaces only its own files)")
    return manifest, foreign


def check_out_folder(out_dir, force: bool = False, flag: str = "--out", keep: tuple = ()) -> None:
    """Refuse an unusable output folder before any computation: the rules of :func:`safe_output`, nothing written.

    Every command with a folder ``--out`` runs this among its option checks (``mbs.cli.options.add_out``),
    so that a long run is not computed only to be refused; :meth:`OutputFolder.commit` looks again.
    """
    _check_target(Path(out_dir), force, flag, keep)


class OutputFolder:
    """A staging folder for a command's result; :meth:`commit` moves it into the output folder.

    Use :func:`safe_output` rather than this class directly.
    """

    def __init__(self, out: Path, staging: Path, manifest: dict | None, foreign: list, command: str,
                 keep: tuple):
        self.out, self.staging, self.previous, self.foreign = out, staging, manifest, set(foreign)
        self.command, self.keep = command, tuple(keep)

    def commit(self) -> list:
        """Move every staged file into place; remove the previous result's other files; write the manifest."""
        names = sorted(p.name for p in self.staging.iterdir() if p.is_file())
        # look again: a long run gives the user time to change or add files in the folder
        self.previous = read_manifest(self.out)
        self.foreign = set(_foreign_files(self.out, self.previous, self.keep))
        clash = sorted((set(names) | {MANIFEST}) & self.foreign)
        if clash:
            raise UsageError(f"{self.out}: {', '.join(clash)} exist(s) and taxisim did not write them; "
                             "move them away or choose a new folder (taxisim never overwrites a user's file)")
        backup = self.staging / ".previous"
        backup.mkdir()
        moved, backed_up = [], []
        try:
            for name in names:
                if (self.out / name).exists():
                    os.replace(self.out / name, backup / name)
                    backed_up.append(name)
                os.replace(self.staging / name, self.out / name)
                moved.append(name)
        except BaseException:  # put the previous result back as it was
            for name in moved:
                with contextlib.suppress(OSError):
                    os.remove(self.out / name)
            for name in backed_up:
                with contextlib.suppress(OSError):
                    os.replace(backup / name, self.out / name)
            raise
        # files maintained by a command (this one's keep, or a study's samples from before) stay, listed
        maintained = (set(self.keep) | _maintained(self.previous)) - self.foreign
        old = set(self.previous["files"]) if self.previous else set()
        for name in sorted(old - set(names) - maintained - self.foreign):  # a changed file is the user's
            with contextlib.suppress(OSError):
                os.remove(self.out / name)
        maintained = {n for n in maintained if (self.out / n).is_file() and n not in names}
        files = {n: {"size": (self.out / n).stat().st_size, "sha256": _sha256(self.out / n)}
                 for n in [*names, *sorted(maintained)]}
        _write_manifest(self.out, self.command, files, maintained)
        return names


#: what must stop writing before a failed command's staging folder is removed (:func:`on_abort`)
_ABORT: list = []


def on_abort(stop):
    """Register ``stop()`` (no arguments) to be called if the innermost :func:`safe_output` block fails, before
    its staging folder is removed: a process still writing into it (the figure process of
    :mod:`mbs.plots.render`) is stopped first, so nothing is left behind. Returns ``stop``."""
    _ABORT.append(stop)
    return stop


@contextlib.contextmanager
def safe_output(out_dir, command: str, force: bool = False, flag: str = "--out", keep: tuple = ()):
    """Yield a staging folder for a command's files; they replace the previous result only on success.

    Parameters
    ----------
    out_dir : the output folder (created if missing)
    command : the taxisim command, recorded in the manifest
    force : write beside files taxisim did not write (never replacing them)
    keep : names in the folder that the command maintains itself (e.g. ``samples.jsonl`` of a resumable
        study); they are listed in the manifest and never removed here

    Raises
    ------
    UsageError
        The target is a file, holds foreign files (without ``force``), cannot be written, or a new file's
        name clashes with a user's file.
    """
    out = Path(out_dir)
    manifest, foreign = _check_target(out, force, flag, keep)
    created = []
    try:
        for parent in reversed([out, *out.parents]):
            if not parent.exists():
                os.mkdir(parent)  # the user's umask
                created.append(parent)
        staging = out / f"{_STAGING_PREFIX}{os.getpid()}-{time.monotonic_ns()}"
        os.mkdir(staging)
    except OSError as exc:
        raise UsageError(f"cannot write {out}: {exc.strerror or exc}") from None
    folder = OutputFolder(out, staging, manifest, foreign, command, keep)
    mark = len(_ABORT)
    try:
        yield staging
        folder.commit()
    except BaseException:
        for stop in reversed(_ABORT[mark:]):  # writers into the staging folder end before it is removed
            with contextlib.suppress(Exception):
                stop()
        shutil.rmtree(staging, ignore_errors=True)
        for p in reversed(created):  # innermost first: folders this call created, if still empty
            with contextlib.suppress(OSError):
                p.rmdir()
        raise
    finally:
        del _ABORT[mark:]
    shutil.rmtree(staging, ignore_errors=True)


def claim_folder(out_dir, command: str, force: bool = False, keep: tuple = ()) -> Path:
    """Check and create an output folder that a command fills as it goes (a resumable study).

    The folder must be new, empty, or hold a previous taxisim result (or foreign files, with ``force``);
    a manifest naming ``keep`` as maintained is written at once, before those files exist, so that a rerun
    after an interrupt recognises them as taxisim's and resumes. Nothing is removed here: the previous
    result's files are replaced when the command commits its own.
    """
    out = Path(out_dir)
    manifest, foreign = _check_target(out, force, "--out", keep)
    if MANIFEST in foreign:
        raise UsageError(f"{out}: {MANIFEST} exists and taxisim did not write it; move it away or choose a new "
                         "folder (taxisim never overwrites a user's file)")
    if manifest is not None and set(keep) <= _maintained(manifest):
        return out
    try:
        for parent in reversed([out, *out.parents]):
            if not parent.exists():
                os.mkdir(parent)  # the user's umask
        _write_manifest(out, command, dict(manifest["files"]) if manifest else {},
                        set(keep) | _maintained(manifest))
    except OSError as exc:
        raise UsageError(f"cannot write {out}: {exc.strerror or exc}") from None
    return out


def check_out_file(path, force: bool = False, flag: str = "--out", taxisim_file=None) -> None:
    """Refuse an unusable output file before any computation: the rules of :func:`safe_file`, nothing written."""
    out = Path(path)
    if out.is_dir():
        raise UsageError(f"{flag} {out} is a folder: give a file name")
    if out.exists() and not force and not (taxisim_file is not None and taxisim_file(out)):
        raise UsageError(f"{flag} {out} exists and taxisim did not write it: choose a new file name, or add "
                         "--force to replace it")


@contextlib.contextmanager
def safe_file(path, force: bool = False, flag: str = "--out", taxisim_file=None):
    """Yield a temporary path next to ``path``; it becomes ``path`` only if the block succeeds.

    An existing ``path`` is replaced only if ``taxisim_file(path)`` says taxisim wrote it, or with
    ``force`` (the user named this one file). Creates the parent folder with the user's umask; an OSError
    (unwritable folder, a folder in the way) is a UsageError.
    """
    out = Path(path)
    check_out_file(out, force, flag, taxisim_file)
    tmp = out.parent / f".{out.stem}.partial-{os.getpid()}{out.suffix}"
    try:
        out.parent.mkdir(parents=True, exist_ok=True, mode=0o777)
        with open(tmp, "wb"):
            pass
    except OSError as exc:
        raise UsageError(f"cannot write {out}: {exc.strerror or exc}") from None
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, out)
    except BaseException:
        with contextlib.suppress(OSError):
            os.remove(tmp)
        raise


def write_json(path: Path, data) -> None:
    """JSON with numpy arrays and scalars as lists and numbers; NaN written as null."""
    def default(o):
        if isinstance(o, np.ndarray):
            return o.tolist()
        if isinstance(o, np.generic):
            return o.item()
        if isinstance(o, Path):
            return str(o)
        raise TypeError(f"not JSON serialisable: {type(o)}")

    def clean(o):
        if isinstance(o, float) and not np.isfinite(o):
            return None
        if isinstance(o, dict):
            return {k: clean(v) for k, v in o.items()}
        if isinstance(o, (list, tuple)):
            return [clean(v) for v in o]
        return o
    text = json.dumps(clean(json.loads(json.dumps(data, default=default))), indent=2)
    Path(path).write_text(text + "\n")


#: tables of at least this many values are formatted by the compiled writer (mbs/cli/_csv_kernel.py); the
#: smaller ones by Python, which is quicker than importing numba for them (~0.3 s, ~1e5 values)
COMPILED_CSV_VALUES = 100_000
#: rows formatted per block (bounds the text held in memory: ~10 MB for 25 columns)
CSV_BLOCK_ROWS = 20000


def write_csv(path: Path, columns: dict, header_comment: str | None = None) -> None:
    """Write equal-length 1-D arrays as CSV columns (first key first), 10 significant digits.

    ``#`` comment lines first, then the header row; every value as ``"%.10g" % value`` writes it. Large
    tables go through the compiled formatter of :mod:`mbs.cli._csv_kernel` (the same bytes, ~20x faster:
    a run's 1 ms time series in ~0.3 s instead of ~4 s), in blocks of rows.
    """
    names = list(columns)
    data = np.column_stack([np.asarray(columns[k], dtype=float) for k in names])
    lines = [] if header_comment is None else [f"# {line}" for line in header_comment.splitlines()]
    lines.append(",".join(names))
    compiled = data.size >= COMPILED_CSV_VALUES
    if compiled:
        from ._csv_kernel import format_rows
    fmt = ",".join(["%.10g"] * len(names))
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")
        if compiled:
            fh.flush()
            for i in range(0, data.shape[0], CSV_BLOCK_ROWS):
                fh.buffer.write(format_rows(data[i:i + CSV_BLOCK_ROWS]))
            return
        for i in range(0, data.shape[0], CSV_BLOCK_ROWS):
            fh.write("\n".join(fmt % tuple(row) for row in data[i:i + CSV_BLOCK_ROWS].tolist()) + "\n")


class BackgroundCSV:
    """:func:`write_csv` in a thread, for a large table written while the main thread does other work.

    The compiled formatter releases the GIL (``nogil``), so a run's time series is formatted while its
    plots are drawn. :meth:`wait` (call it before the output folder is closed) re-raises the writer's
    error. A daemon thread: an interrupted command does not wait for it at exit (its staging folder is
    removed as for any interrupted command).
    """

    def __init__(self, path: Path, columns: dict, header_comment: str | None = None):
        import threading

        self._error = None

        def work():
            try:
                write_csv(path, columns, header_comment)
            except BaseException as exc:  # noqa: BLE001 - handed to the main thread by wait()
                self._error = exc

        self._thread = threading.Thread(target=work, name=f"write {Path(path).name}", daemon=True)
        self._thread.start()

    def wait(self) -> None:
        self._thread.join()
        if self._error is not None:
            raise self._error


def write_table(path: Path, header, rows, header_comment: str | None = None) -> None:
    """Write rows of mixed text and numbers as CSV (numbers with 10 significant digits), ``#`` comment lines
    first, then the header row (for tables with a text column, e.g. the response a row belongs to)."""
    def cell(v):
        if isinstance(v, str):
            return v
        return f"{float(v):.10g}"

    lines = [] if header_comment is None else [f"# {line}" for line in header_comment.splitlines()]
    lines.append(",".join(header))
    lines.extend(",".join(cell(v) for v in row) for row in rows)
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")
