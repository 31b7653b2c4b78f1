#!/usr/bin/env bash
# The test command: installs, builds and runs every test (unit and closed-loop).
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/build.sh
ctest --test-dir build --output-on-failure -j"$(nproc)"
