#!/usr/bin/env bash
# PCA against scikit-learn 1.2 (Debian python3-sklearn), side by side in one run:
# IncrementalPCA.partial_fit (batches of 10 and 100, M = 10 000) and PCA.fit
# (svd_solver 'full' and what 'auto' picks) against IncrementalPca::Update and
# FitPca (full, and truncated with max_rank) at D = 8, 200, 2000, on the same
# files (written by nrmc-bench-pca-sklearn, read by both). Prints the table of
# BENCHMARKS.md, "PCA against scikit-learn": medians over REPS repetitions, the
# sides alternating per repetition so a change of load hits both.
#
#   bash deploy/bench-pca.sh            # BUILD=build REPS=5 THREADS=1 (BIN=prebuilt binary)
#
# THREADS is scikit-learn's BLAS thread count (OPENBLAS_NUM_THREADS); nrmc
# always runs its BLAS on one thread (core/leading_svd.cc).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD:-$here/build}
reps=${REPS:-5}
threads=${THREADS:-1}
python=/usr/bin/python3   # Debian's, where python3-sklearn is installed
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

bin=${BIN:-}   # a prebuilt nrmc-bench-pca-sklearn, else built here
if [ -z "$bin" ]; then
  cmake --build "$build" --target nrmc-bench-pca-sklearn -j2 >/dev/null
  bin=$build/tests/nrmc-bench-pca-sklearn
fi
export OPENBLAS_NUM_THREADS=$threads OMP_NUM_THREADS=$threads
"$bin" write "$work"
echo "start: $(uptime)"
for rep in $(seq "$reps"); do
  "$python" "$here/tests/bench/pca_sklearn.py" run "$work" 1 >>"$work/lines"
  "$bin" run "$work" 1 >>"$work/lines"
  echo "repetition $rep done: $(uptime)" >&2
done
echo "end: $(uptime)"
echo "sklearn BLAS: $("$python" -c 'import numpy, threadpoolctl; print([(i["internal_api"], i["version"], i["num_threads"]) for i in threadpoolctl.threadpool_info()])' 2>/dev/null || echo unknown), THREADS=$threads"
"$python" "$here/tests/bench/pca_sklearn.py" table "$work/lines"
