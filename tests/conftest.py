"""Shared fixtures for the cross-component tests: where the built binary and the data are."""
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
BUILD = pathlib.Path(os.environ.get("FRAMELESS_BUILD", ROOT / "build"))
SHARED_DATA = ROOT.parent / "shared" / "data"


@pytest.fixture(scope="session")
def frameless_bin():
    path = BUILD / "bin" / "frameless"
    if not path.exists():
        pytest.fail(f"{path} is missing: run `make build` first")
    return path


@pytest.fixture
def run_frameless(frameless_bin):
    """Runs the binary with arguments; returns the CompletedProcess (text, never raises)."""
    def run(*args, timeout=120):
        return subprocess.run([str(frameless_bin), *map(str, args)], capture_output=True, text=True,
                              timeout=timeout)
    return run


@pytest.fixture(scope="session")
def shared_data():
    if not SHARED_DATA.is_dir():
        pytest.skip(f"shared test data not found at {SHARED_DATA}")
    return SHARED_DATA
