"""docs/PYTHON.md's walk-through (examples/python/walkthrough.py) runs as written."""

import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_the_walkthrough_runs(tmp_path):
    done = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "python" / "walkthrough.py")],
        cwd=tmp_path, capture_output=True, text=True, timeout=600, check=False,
    )
    assert done.returncode == 0, done.stderr
    assert "= minus the mean search time" in done.stdout
    assert "search time" in done.stdout.splitlines()[-1]
