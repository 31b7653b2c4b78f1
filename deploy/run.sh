#!/usr/bin/env bash
# The main job: installs, builds and runs the motion-canceling loop on the
# default configuration (oscillatory sway, 4 points, 100 Hz, lockstep) in every
# control mode, then prints the cancellation ratio of each. Extra arguments go
# to nrmc-simulate (e.g. --motion throbbing). Until the DDS process graph
# lands, this runs the in-process reference loop.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/build.sh >/dev/null
out=build/run
mkdir -p "$out"
for mode in passive feedback predictive oracle; do
  ./build/components/simulate/nrmc-simulate --mode "$mode" --json "$out/$mode.json" "$@"
  echo
done
echo "mode        rho       dB      residual px"
for mode in passive feedback predictive oracle; do
  awk -v mode="$mode" -F'[:,]' '
    /"ratio"/ {r=$2} /"ratio_db"/ {d=$2} /"residual_rms_px"/ {p=$2}
    END {printf "%-10s %8.4f %7.1f %10.3f\n", mode, r, d, p}' "$out/$mode.json"
done
echo "summaries: $out/<mode>.json"
