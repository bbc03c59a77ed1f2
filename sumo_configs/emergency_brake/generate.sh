#!/usr/bin/env bash
# Regenerate emergency_brake.net.xml from the plain-XML sources (run from anywhere).
set -euo pipefail
cd "$(dirname "$0")"
PY="${PYTHON:-../../.venv/bin/python}"
export SUMO_HOME="${SUMO_HOME:-$("$PY" -c 'import sumo; print(sumo.SUMO_HOME)')}"
"$SUMO_HOME/bin/netconvert" --node-files emergency_brake.nod.xml --edge-files emergency_brake.edg.xml \
    --no-turnarounds --output-file emergency_brake.net.xml --output.street-names false
