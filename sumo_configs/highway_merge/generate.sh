#!/usr/bin/env bash
# Regenerate highway_merge.net.xml from the plain-XML sources (run from anywhere).
set -euo pipefail
cd "$(dirname "$0")"
PY="${PYTHON:-../../.venv/bin/python}"
export SUMO_HOME="${SUMO_HOME:-$("$PY" -c 'import sumo; print(sumo.SUMO_HOME)')}"
"$SUMO_HOME/bin/netconvert" --node-files highway_merge.nod.xml --edge-files highway_merge.edg.xml \
    --connection-files highway_merge.con.xml --no-turnarounds --output-file highway_merge.net.xml
