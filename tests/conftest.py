"""Shared test fixtures."""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

import pytest

from mbs.cli import main


@pytest.fixture
def cli(capsys):
    """Run ``taxisim ARGV...``; returns (exit status, stdout, stderr). Arguments are turned into strings."""
    def run(*argv):
        code = main([str(a) for a in argv])
        out = capsys.readouterr()
        return code, out.out, out.err
    return run


def folder_digest(folder) -> dict:
    """{relative path: (mode, sha256)} of every file and folder below ``folder`` (what a command may not touch)."""
    folder = Path(folder)
    out = {}
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            p = Path(root) / name
            rel = str(p.relative_to(folder))
            digest = hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "dir"
            out[rel] = (p.stat().st_mode, digest)
    return out


def assert_png(path, min_size=(400, 300)) -> None:
    """A PNG that decodes, at least ``min_size`` (width, height) pixels, and is not blank (pixel variance)."""
    from matplotlib import image

    img = image.imread(str(path))
    height, width = img.shape[:2]
    assert width >= min_size[0] and height >= min_size[1], (path, img.shape)
    assert float(img[..., :3].var()) > 1e-3, f"{path} looks blank"


@pytest.fixture(autouse=True, scope="session")
def _private_cache_dir(tmp_path_factory):
    """Disk caches (the gear-law check, psd_reference.statlin.law_check_cache_dir) in a folder of this test
    session, not the user's ~/.cache: a test never sees a result another session left (subprocesses inherit
    the variable)."""
    old = os.environ.get("TAXISIM_CACHE_DIR")
    os.environ["TAXISIM_CACHE_DIR"] = str(tmp_path_factory.mktemp("taxisim-cache"))
    yield
    if old is None:
        os.environ.pop("TAXISIM_CACHE_DIR", None)
    else:
        os.environ["TAXISIM_CACHE_DIR"] = old
