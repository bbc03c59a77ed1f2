#!/usr/bin/env bash
# Regenerate lanes_<n>.net.xml (n = 1..6) from the plain-XML sources (run from anywhere).
# highway-env's highway road is n straight 4-m lanes, 10 km long; the highway world picks
# the network whose lane count matches the env's "lanes_count".
set -euo pipefail
cd "$(dirname "$0")"
PY="${PYTHON:-../../.venv/bin/python}"
export SUMO_HOME="${SUMO_HOME:-$("$PY" -c 'import sumo; print(sumo.SUMO_HOME)')}"
for n in 1 2 3 4 5 6; do
    "$SUMO_HOME/bin/netconvert" --node-files highway_env.nod.xml --edge-files highway_env.edg.xml \
        --default.lanenumber "$n" --no-turnarounds --output-file "lanes_$n.net.xml" \
        --output.street-names false
done
