#!/usr/bin/env bash
# Installs the third-party judges of the MCAP recordings (tests/recorder/mcap_judge.js)
# and of the live bridge (tests/bridge/ws_judge.js) into DIR/node_modules when
# missing: @mcap/core (the MCAP reader), Foxglove's OMG IDL parser and CDR decoder,
# and Foxglove's WebSocket protocol client with ws (node 20 has no WebSocket of its
# own). Versions pinned; idempotent (nothing is fetched when they are there). Needs
# node and npm (Debian: nodejs, npm; deploy/install.sh).
#   bash deploy/npm-judge.sh build/npm-judge
set -euo pipefail
dir="${1:?usage: npm-judge.sh DIR}"
packages=(@mcap/core@2.2.2 @foxglove/omgidl-parser@1.1.0 @foxglove/omgidl-serialization@1.0.3
          @foxglove/ws-protocol@0.8.0 ws@8.23.0)
mkdir -p "$dir"
have=1
for p in "${packages[@]}"; do
  name="${p%@*}" version="${p##*@}"
  f="$dir/node_modules/$name/package.json"
  if [ ! -f "$f" ] || ! grep -q "\"version\": \"$version\"" "$f"; then have=0; fi
done
if [ "$have" = 1 ]; then
  echo "npm-judge: ${packages[*]} present in $dir"
  exit 0
fi
command -v npm >/dev/null || { echo "npm-judge: npm is missing (deploy/install.sh installs it)" >&2; exit 1; }
[ -f "$dir/package.json" ] || echo '{"name": "nrmc-npm-judge", "private": true}' > "$dir/package.json"
echo "npm-judge: installing ${packages[*]} into $dir"
npm install --prefix "$dir" --no-audit --no-fund --save-exact "${packages[@]}"
