#!/usr/bin/env bash
# The Python the field tests check exported missions with: pymavlink (the MAVLink project's own
# waypoint loader), shapely and geojson, none of them ARSOn's. Made once into target/py.
#   scripts/python-env.sh            # creates or updates target/py
#   target/py/bin/python3 -c 'import pymavlink'
set -euo pipefail
cd "$(dirname "$0")/.."
venv=target/py
if [ ! -x "$venv/bin/python3" ]; then
    mkdir -p target
    python3 -m venv "$venv"
fi
"$venv/bin/python3" -m pip install -q --disable-pip-version-check -r tests/python/requirements.txt
"$venv/bin/python3" -c 'import pymavlink, shapely, geojson; print("python for the field tests:", pymavlink.__version__ if hasattr(pymavlink, "__version__") else "pymavlink", shapely.__version__, geojson.__version__)'
