"""Ctrl-C interrupts a long call: KeyboardInterrupt, at once, with its agent processes shut
down."""

import os
import select
import signal
import subprocess
import sys
import textwrap

import pytest

CHILD = textwrap.dedent(
    """
    import sys, arson
    told = []
    def progress(done, total):
        if not told:
            told.append(1)
            print("running", flush=True)
    try:
        arson.run(runs=10**7, grid="20x20", agents=2, progress=progress, **OPTIONS)
    except KeyboardInterrupt:
        print("interrupted", flush=True)
        # The engine runs again after an interrupted experiment.
        print(len(arson.run(runs=3, transport="inproc")), flush=True)
        sys.exit(0)
    sys.exit(3)
    """
)


@pytest.mark.parametrize(
    "options", [dict(transport="inproc"), dict(transport="ipc", ipc_name="pyint")]
)
def test_ctrl_c_interrupts_a_run(options):
    if "ipc_name" in options:
        options = dict(options, ipc_name=f"pyint{os.getpid() % 10000}")
    code = CHILD.replace("**OPTIONS", "**" + repr(options))
    child = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        # At most 60 s for the experiment to start.
        ready, _, _ = select.select([child.stdout], [], [], 60)
        assert ready, "the child did not start its experiment within 60 s"
        assert child.stdout.readline().strip() == "running"
        child.send_signal(signal.SIGINT)
        out, err = child.communicate(timeout=60)
    finally:
        if child.poll() is None:
            child.kill()
    assert child.returncode == 0, err
    assert out.split() == ["interrupted", "3"], (out, err)
    if "ipc_name" in options:
        left = subprocess.run(
            ["pgrep", "-f", f"arson.agent.*{options['ipc_name']}"], capture_output=True, text=True
        ).stdout.split()
        assert left == [], f"agent processes left running: {left}"
