"""The package's tests run against the installed ``arson`` (``pip install ./python``), and
against the ``arson`` binary built beside it for the command line's answers."""

import os
import pathlib
import shutil
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def arson_bin():
    """The ``arson`` command line of this checkout: ``$ARSON_BIN``, else target/debug/arson."""
    path = os.environ.get("ARSON_BIN") or str(ROOT / "target" / "debug" / "arson")
    if not os.path.exists(path):
        found = shutil.which("arson")
        if found is None:
            pytest.fail(f"no arson binary at {path}: cargo build --bins first, or set ARSON_BIN")
        path = found
    return path


@pytest.fixture(scope="session")
def cli(arson_bin):
    """Runs the ``arson`` command line; returns its standard output (fails on a non-zero exit)."""

    def run(*args):
        done = subprocess.run(
            [arson_bin, *args], capture_output=True, text=True, timeout=600, check=False
        )
        assert done.returncode == 0, f"arson {' '.join(args)}: {done.stderr}"
        return done.stdout

    return run
