#!/usr/bin/env bash
# The transport baseline: ddsperf (package cyclonedds-tools) ping/pong on the
# project's Cyclone configuration (deploy/cyclonedds-loopback.xml unless
# CYCLONEDDS_URI is set) and a domain of its own, printing the one-way latency
# (half the round trip, as ddsperf reports it) per payload size.
#   bash deploy/ddsperf.sh [--domain N] [--rate HZ] [--seconds S] [SIZE_BYTES...]
# Defaults: domain 200, 200 Hz, 6 s per size, sizes 200 400 307400 (twist,
# features, a 640x480 mono8 image). Sourced (`source deploy/ddsperf.sh`), it
# only defines ddsperf_oneway DOMAIN RATE SIZE SECONDS -> "p50 p99" in us
# (env: DDSPERF_TRIGGER=listener|waitset, how ping and pong take their samples,
# ddsperf's default listener; DDSPERF_PREFIX, a command to run both under, e.g.
# "chrt -f 84").
set -euo pipefail

ddsperf_oneway() {
  local domain=$1 rate=$2 size=$3 seconds=$4 trigger=${DDSPERF_TRIGGER:-listener} prefix=()
  read -r -a prefix <<<"${DDSPERF_PREFIX:-}"
  "${prefix[@]}" timeout $((seconds + 4)) ddsperf -i "$domain" pong "$trigger" >/dev/null 2>&1 &
  local pong=$!
  sleep 0.5
  # ddsperf prints one line per second; the last full second's percentiles are kept.
  "${prefix[@]}" timeout "$seconds" ddsperf -i "$domain" -D "$((seconds - 1))" ping "${rate}Hz" size "$size" "$trigger" 2>/dev/null |
    awk '/ size / && / 50% / { for (i = 1; i <= NF; i++) { if ($i == "50%") p50 = $(i+1); if ($i == "99%") p99 = $(i+1) } }
         END { gsub("us", "", p50); gsub("us", "", p99); printf "%s %s", p50, p99 }' || true
  kill "$pong" 2>/dev/null || true
  wait "$pong" 2>/dev/null || true
}

if [[ "${BASH_SOURCE[0]}" != "$0" ]]; then return 0; fi

cd "$(dirname "$0")/.."
domain=200 rate=200 seconds=6 sizes=()
while [ $# -gt 0 ]; do
  case "$1" in
    --domain) domain=$2; shift 2 ;;
    --rate) rate=$2; shift 2 ;;
    --seconds) seconds=$2; shift 2 ;;
    -h|--help) sed -n '2,9p' "$0"; exit 0 ;;
    -*) echo "ddsperf.sh: unknown option $1" >&2; exit 2 ;;
    *) sizes+=("$1"); shift ;;
  esac
done
[ ${#sizes[@]} -eq 0 ] && sizes=(200 400 307400)
for v in "$domain" "$rate" "$seconds" "${sizes[@]}"; do
  [[ "$v" =~ ^[0-9]+$ ]] || { echo "ddsperf.sh: '$v' is not a non-negative integer" >&2; exit 2; }
done
[ "$domain" -le 230 ] || { echo "ddsperf.sh: --domain $domain: ids above 230 do not work (port arithmetic)" >&2; exit 2; }
[ "$seconds" -ge 2 ] || { echo "ddsperf.sh: --seconds must be >= 2" >&2; exit 2; }
command -v ddsperf >/dev/null || { echo "ddsperf.sh: ddsperf not found (apt-get install cyclonedds-tools; deploy/install.sh does)" >&2; exit 2; }
export CYCLONEDDS_URI="${CYCLONEDDS_URI:-file://$PWD/deploy/cyclonedds-loopback.xml}"
echo "ddsperf one-way latency on $CYCLONEDDS_URI, domain $domain, $rate Hz, $seconds s per size (p50 / p99, us):"
status=0
for size in "${sizes[@]}"; do
  read -r p50 p99 <<<"$(ddsperf_oneway "$domain" "$rate" "$size" "$seconds")"
  if [ -z "${p50:-}" ]; then
    printf "  %8s B   no samples (is the domain in use?)\n" "$size"
    status=1
  else
    printf "  %8s B   p50 %8s   p99 %8s\n" "$size" "$p50" "$p99"
  fi
done
exit $status
