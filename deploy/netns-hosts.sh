#!/usr/bin/env bash
# Namespace "hosts" on this machine, for multi-host runs and tests without a
# second machine (root, or sudo; needs iproute2's `ip`).
#
#   bash deploy/netns-hosts.sh up TAG N [INVENTORY]   # N hosts; writes INVENTORY and prints it
#   bash deploy/netns-hosts.sh down TAG               # removes every namespace of TAG
#
# `up` creates, with nothing added to the root namespace:
#   nrmc-TAG-br          a namespace holding the bridge br0 (STP off, no delay)
#   nrmc-TAG-h1 .. hN    one namespace per host: lo up, eth0 = 10.213.0.(10+i)/24,
#                        the peer of veth-hI in nrmc-TAG-br, enslaved to br0
# and writes an inventory (default /tmp/nrmc-netns-TAG.pbtxt) naming the hosts
# h1..hN with their namespace, address and interface, and a placement of the
# five components: camera-sim on h1, the other four spread over h2..hN
# (N = 3: feature-tracker + manifold-learner on h2, predictor +
# servo-controller on h3). Run a graph on them with
#   bash deploy/run-hosts.sh compose/oscillatory.pbtxt /tmp/nrmc-netns-TAG.pbtxt
# Each TAG's hosts have their own bridge, so TAGs never hear each other even
# with the same addresses (NRMC_NETNS_SUBNET=A.B.C picks another /24 anyway).
# TAG: 1-12 lowercase letters or digits; N: 1..40. `up` fails if TAG is
# already up, and removes what it created if it fails half way. `down` also
# kills (SIGKILL, by pid) any process still inside TAG's namespaces.
set -euo pipefail

usage() {
  echo "usage: bash deploy/netns-hosts.sh up TAG N [INVENTORY] | down TAG" >&2
  exit 2
}

check_tag() {
  [[ "$1" =~ ^[a-z0-9]{1,12}$ ]] || { echo "netns-hosts: TAG '$1' must be 1-12 of [a-z0-9]" >&2; exit 2; }
}

# The namespaces of a tag, exactly (nrmc-ab-* must not match tag "a").
namespaces_of() {
  ip netns list 2>/dev/null | awk '{print $1}' | grep -E "^nrmc-$1-(br|h[0-9]+)\$" || true
}

down() {
  local tag=$1 ns pid
  for ns in $(namespaces_of "$tag"); do
    for pid in $(ip netns pids "$ns" 2>/dev/null || true); do
      kill -KILL "$pid" 2>/dev/null || true
    done
    ip netns delete "$ns" 2>/dev/null || true
  done
}

up() {
  local tag=$1 n=$2 inventory=$3
  local subnet=${NRMC_NETNS_SUBNET:-10.213.0}
  if ! [[ "$n" =~ ^[0-9]+$ ]] || [ "$n" -lt 1 ] || [ "$n" -gt 40 ]; then
    echo "netns-hosts: N must be 1..40" >&2
    exit 2
  fi
  [[ "$subnet" =~ ^(10|172|192)\.[0-9]{1,3}\.[0-9]{1,3}$ ]] ||
    { echo "netns-hosts: NRMC_NETNS_SUBNET '$subnet' must be a private A.B.C" >&2; exit 2; }
  if [ -n "$(namespaces_of "$tag")" ]; then
    echo "netns-hosts: tag $tag is already up ($(namespaces_of "$tag" | tr '\n' ' ')); run: down $tag" >&2
    exit 1
  fi
  trap 'echo "netns-hosts: setup failed, removing tag '"$tag"'" >&2; down '"$tag"'' ERR
  local br=nrmc-$tag-br
  ip netns add "$br"
  ip -n "$br" link set lo up
  ip -n "$br" link add br0 type bridge stp_state 0 forward_delay 0
  ip -n "$br" link set br0 up
  local i host
  for i in $(seq 1 "$n"); do
    host=nrmc-$tag-h$i
    ip netns add "$host"
    ip -n "$host" link set lo up
    # Both ends are created from inside the bridge namespace: no device ever
    # exists in the root namespace.
    ip -n "$br" link add "veth-h$i" type veth peer name eth0 netns "$host"
    ip -n "$br" link set "veth-h$i" master br0
    ip -n "$br" link set "veth-h$i" up
    ip -n "$host" addr add "$subnet.$((10 + i))/24" dev eth0
    ip -n "$host" link set eth0 up
  done
  trap - ERR

  local components=(feature-tracker manifold-learner predictor servo-controller)
  {
    echo "# Written by deploy/netns-hosts.sh up $tag $n: $n network namespaces on the bridge"
    echo "# br0 of namespace $br (remove them with: bash deploy/netns-hosts.sh down $tag)."
    echo "name: \"netns-$tag\""
    for i in $(seq 1 "$n"); do
      echo "host {"
      echo "  name: \"h$i\" address: \"$subnet.$((10 + i))\" interface: \"eth0\" netns: \"nrmc-$tag-h$i\""
      if [ "$n" -eq 1 ] || [ "$i" -eq 1 ]; then
        [ "$i" -eq 1 ] && echo "  component: \"camera-sim\""
        if [ "$n" -eq 1 ]; then for c in "${components[@]}"; do echo "  component: \"$c\""; done; fi
      else
        for k in 0 1 2 3; do
          [ $((2 + k * (n - 1) / 4)) -eq "$i" ] && echo "  component: \"${components[$k]}\""
        done
      fi
      echo "}"
    done
  } >"$inventory"
  cat "$inventory"
  echo "netns-hosts: $n hosts up (tag $tag); inventory written to $inventory" >&2
}

[ $# -ge 2 ] || usage
case "$1" in
  up)
    if [ $# -lt 3 ] || [ $# -gt 4 ]; then usage; fi
    check_tag "$2"
    up "$2" "$3" "${4:-/tmp/nrmc-netns-$2.pbtxt}"
    ;;
  down)
    [ $# -eq 2 ] || usage
    check_tag "$2"
    down "$2"
    ;;
  *) usage ;;
esac
