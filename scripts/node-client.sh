#!/usr/bin/env bash
# The Foxglove WebSocket client the tests and `bench.sh foxglove` drive (@foxglove/ws-protocol
# under Node.js, tests/foxglove_bridge/client): its packages from the lockfile, npm ci, once
# per lockfile (a later run finds them and skips this); Node.js and npm from apt where
# missing (as root), as test.sh installs its browser.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
client="$root/tests/foxglove_bridge/client"
fail() { echo "node-client.sh: error: $*" >&2; exit 1; }
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  if [ "$(id -u)" -ne 0 ] || ! command -v apt-get >/dev/null; then
    fail "the Foxglove client needs Node.js >= 18 and npm: apt-get install nodejs npm as root"
  fi
  echo "node-client.sh: installing nodejs and npm (apt) for the Foxglove client" >&2
  { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
      --no-install-recommends nodejs npm >/dev/null; } ||
    fail "apt-get could not install nodejs npm"
fi
major=$(node -p 'process.versions.node.split(".")[0]')
[ "$major" -ge 18 ] || fail "Node.js $(node --version) is older than 18"
stamp="$client/node_modules/.lockfile.sha256"
hash=$(sha256sum "$client/package-lock.json" | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$hash" ]; then
  echo "node-client.sh: installing the Foxglove client's packages (npm ci)" >&2
  npm ci --prefix "$client" --no-audit --no-fund --loglevel=error >/dev/null ||
    fail "npm ci could not install $client/package-lock.json"
  echo "$hash" > "$stamp"
fi
