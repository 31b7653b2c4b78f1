#!/usr/bin/env bash
# The main job: installs the Debian packages, builds, and runs the full
# process graph (camera-sim, feature-tracker, manifold-learner, predictor,
# servo-controller over Cyclone DDS on loopback) on compose/oscillatory.pbtxt:
# 10 s of learning, 20 s of predictive cancelling, lockstep at 100 Hz. Prints
# the summary (rho, prediction error, per-hop latency) and the path of its
# JSON. Extra arguments go to nrmc-launch (e.g. --quiet, --domain 7).
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/build.sh >/dev/null
exec bash deploy/run-local.sh compose/oscillatory.pbtxt --out out/run-oscillatory --quiet "$@"
