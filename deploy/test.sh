#!/usr/bin/env bash
# The test command: installs, builds and runs every test (unit and closed-loop),
# then every fuzzer for its CI budget (deploy/fuzz.sh: a clang build of its own).
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/build.sh
ctest --test-dir build --output-on-failure -j"$(nproc)"
bash deploy/fuzz.sh --seconds 15
