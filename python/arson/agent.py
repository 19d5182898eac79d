"""One UAV as its own process, hosted by Python: ``python -m arson.agent ARGS``.

An experiment of ``arson.run(transport="ipc")`` (or ``"zenoh"``) starts one of these per UAV,
with the arguments of ``arson-agent``; it serves until the experiment ends and exits with
``arson-agent``'s exit code.
"""

import sys

from arson._arson import agent_main


def main() -> None:
    """Serves as ``arson-agent`` with this process's arguments, then exits."""
    sys.exit(agent_main(["arson-agent", *sys.argv[1:]]))


if __name__ == "__main__":
    main()
