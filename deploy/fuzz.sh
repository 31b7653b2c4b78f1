#!/usr/bin/env bash
# Builds the libFuzzer harnesses (tests/fuzz; clang, ASan + UBSan + LeakSanitizer,
# no recovery) into build-fuzz/ and runs each for a fixed time on a copy of its
# committed seed corpus (tests/fuzz/corpus/<harness>/). Fails (exit 1) on any
# crash, leak, undefined behaviour, timeout (10 s for one input) or
# out-of-memory, printing the reproducer and the command that replays it.
#   bash deploy/fuzz.sh                          # CI: 15 s per harness (deploy/test.sh)
#   bash deploy/fuzz.sh --seconds 300            # the longer run
#   bash deploy/fuzz.sh --seconds 60 cdr_fuzz    # some harnesses only
# New inputs the fuzzers found stay in build-fuzz/fuzz-runs/<harness>/corpus;
# the committed corpus is only read.
set -euo pipefail
cd "$(dirname "$0")/.."

all=(compose_fuzz component_config_fuzz inventory_fuzz recording_fuzz model_store_fuzz cdr_fuzz update_request_fuzz)
seconds=15
harnesses=()
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    --seconds=*) seconds="${1#--seconds=}"; shift ;;
    -h|--help) sed -n '2,12p' "$0"; exit 0 ;;
    -*) echo "fuzz: unknown flag $1" >&2; exit 2 ;;
    *) harnesses+=("$1"); shift ;;
  esac
done
[ ${#harnesses[@]} -gt 0 ] || harnesses=("${all[@]}")

bash deploy/install.sh
build="${NRMC_FUZZ_BUILD_DIR:-build-fuzz}"
start=$(date +%s)
if [ ! -f "$build/CMakeCache.txt" ]; then  # configured once; cmake re-runs itself when a CMakeLists changes
  launcher=()
  if command -v ccache >/dev/null; then
    launcher=(-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
  fi
  # Build type "Fuzz": no flags of its own (the top-level CMakeLists adds -O1
  # and the sanitizers); asserts stay on.
  cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Fuzz -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
    -DNRMC_BUILD_FUZZERS=ON -DNRMC_BUILD_TESTS=OFF "${launcher[@]}" >/dev/null
fi
cmake --build "$build" -j"$(nproc)" --target "${harnesses[@]}"
echo "fuzz: built ${#harnesses[@]} harnesses in $(( $(date +%s) - start )) s"

dict_of() {
  case "$1" in
    compose_fuzz|component_config_fuzz) echo tests/fuzz/compose.dict ;;
    inventory_fuzz) echo tests/fuzz/inventory.dict ;;
    recording_fuzz|model_store_fuzz) echo tests/fuzz/record.dict ;;
  esac
}

runs="$build/fuzz-runs"
passed=0 failed=0
summary=()
for h in "${harnesses[@]}"; do
  seeds="tests/fuzz/corpus/$h"
  [ -d "$seeds" ] || { echo "fuzz: no seed corpus $seeds" >&2; exit 2; }
  work="$runs/$h"
  rm -rf "$work"
  mkdir -p "$work/corpus"
  args=(-max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$work/")
  dict="$(dict_of "$h")"
  [ -z "$dict" ] || args+=(-dict="$dict")
  echo "fuzz: $h: ${seconds} s on $seeds"
  set +e
  "$build/tests/fuzz/$h" "${args[@]}" "$work/corpus" "$seeds" >"$work/log" 2>&1
  rc=$?
  set -e
  # The median of the exec/s libFuzzer reports along the run.
  median=$(grep -o 'exec/s: [0-9]*' "$work/log" | awk '{print $2}' | sort -n |
           awk '{v[NR] = $1} END {if (NR == 0) print "?"; else if (NR % 2) print v[(NR + 1) / 2]; else print int((v[NR / 2] + v[NR / 2 + 1]) / 2)}')
  runs_done=$(grep -o 'stat::number_of_executed_units: [0-9]*' "$work/log" | awk '{print $2}' | tail -n 1)
  reproducers=$(find "$work" -maxdepth 1 -type f \( -name 'crash-*' -o -name 'leak-*' -o -name 'timeout-*' -o -name 'oom-*' \) | sort)
  if [ "$rc" -ne 0 ] || [ -n "$reproducers" ]; then
    failed=$((failed + 1))
    summary+=("$h: FAILED (exit $rc)")
    echo "fuzz: $h FAILED (exit $rc); the end of its log ($work/log):" >&2
    tail -n 60 "$work/log" >&2
    for r in $reproducers; do
      echo "fuzz: reproducer: $r (replay: $build/tests/fuzz/$h $r)" >&2
    done
  else
    passed=$((passed + 1))
    summary+=("$h: ok, ${runs_done:-?} inputs, median ${median} exec/s")
  fi
done
for line in "${summary[@]}"; do echo "fuzz: $line"; done
echo "fuzz: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
