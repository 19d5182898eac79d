"""One UAV as its own process, hosted by Python: ``python -m arson.agent ARGS``.

An experiment of ``arson.run(transport="ipc")`` (or ``"zenoh"``) starts one of these per UAV,
with the arguments of ``arson-agent``; it serves until the experiment ends and exits with
``arson-agent``'s exit code.
"""

import base64
import os
import pickle
import sys

from arson._arson import PROTOTYPE_VAR, agent_main, set_policy


def main() -> None:
    """Serves as ``arson-agent`` with this process's arguments, then exits. A policy written in
    Python comes pickled in the environment (see ``arson.run``)."""
    pickled = os.environ.get(PROTOTYPE_VAR)
    if pickled:
        set_policy(pickle.loads(base64.b64decode(pickled)))
    sys.exit(agent_main(["arson-agent", *sys.argv[1:]]))


if __name__ == "__main__":
    main()
