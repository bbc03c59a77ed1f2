#!/usr/bin/env bash
# Regenerate paper.net.xml from the plain-XML sources (run from anywhere).
set -euo pipefail
cd "$(dirname "$0")"
PY="${PYTHON:-../../.venv/bin/python}"
export SUMO_HOME="${SUMO_HOME:-$("$PY" -c 'import sumo; print(sumo.SUMO_HOME)')}"
"$SUMO_HOME/bin/netconvert" --node-files paper.nod.xml --edge-files paper.edg.xml \
    --no-turnarounds --output-file paper.net.xml --output.street-names false
