"""Shared helpers for the Python package's tests: the command-line binary to
compare with, PFM and PNG readers, and a scratch folder."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
SCENES = REPO / "scenes"


def _binary() -> Path:
    given = os.environ.get("ILLUME_BIN")
    if given:
        return Path(given)
    for profile in ("release", "dist", "debug"):
        candidate = REPO / "target" / profile / "illume"
        if candidate.exists():
            return candidate
    found = shutil.which("illume")
    if found:
        return Path(found)
    raise RuntimeError(
        "the illume binary is needed to compare with: build it (cargo build --release) "
        "or set ILLUME_BIN"
    )


@pytest.fixture(scope="session")
def illume_bin() -> Path:
    return _binary()


def run_cli(*args: object, check: bool = True, cwd: object = None) -> subprocess.CompletedProcess:
    """Runs the illume binary with arguments; fails the test on a non-zero exit if ``check``."""
    p = subprocess.run([str(_binary()), *map(str, args)], capture_output=True, text=True, cwd=cwd)
    if check and p.returncode != 0:
        raise AssertionError(f"illume {' '.join(map(str, args))} exited {p.returncode}:\n{p.stderr}")
    return p


def cli_error(*args: object) -> dict:
    """The first --json-errors object of a failing illume command."""
    p = run_cli(*args, "--json-errors", check=False)
    assert p.returncode != 0, f"expected illume {args} to fail"
    for line in p.stderr.splitlines():
        line = line.strip()
        if line.startswith("{"):
            return json.loads(line)
    raise AssertionError(f"no JSON error in: {p.stderr}")


def read_pfm(path: Path) -> np.ndarray:
    """A PFM file as (H, W, 3) float32, top row first (the file stores the bottom row first)."""
    data = Path(path).read_bytes()
    header, rest = data.split(b"\n", 1)
    assert header == b"PF"
    dims, rest = rest.split(b"\n", 1)
    scale, body = rest.split(b"\n", 1)
    w, h = map(int, dims.split())
    assert float(scale) < 0, "little-endian"
    pixels = np.frombuffer(body, dtype="<f4").reshape(h, w, 3)
    return pixels[::-1]


def read_png(path: Path) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(path).convert("RGB"))


@pytest.fixture
def tmp(tmp_path: Path) -> Path:
    return tmp_path


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """In CI (CI set) a skipped test is a failure: .ci/run installs all a test needs."""
    outcome = yield
    report = outcome.get_result()
    if report.skipped and os.environ.get("CI"):
        report.outcome = "failed"
        report.longrepr = f"skipped in CI, where every test must run: {report.longrepr}"
