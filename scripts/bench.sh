#!/usr/bin/env bash
# A benchmark of benchmarks/: bootstrap (idempotent), then `python -m benchmarks.NAME ARGS`
# with the workspace overlay sourced.  NAME: sim, record, loop, soak, loss, alloc, tune,
# dashboard, foxglove, profile or starts; --help after NAME lists its options.  Benchmarks print figures, not tests.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
names="sim record loop soak loss alloc tune dashboard foxglove profile starts"
name=${1:-}
if [ -z "$name" ] || [[ " $names " != *" $name "* ]]; then
  echo "bench.sh: error: give a benchmark name, one of: $names" >&2
  exit 2
fi
shift
bash "$root/scripts/bootstrap.sh"
[ "$name" != foxglove ] || bash "$root/scripts/node-client.sh"     # its client, Node.js
cd "$root"
set +u                      # the overlay's setup.sh reads unset variables
. "$root/ros2_ws/install/setup.sh"
set -u
exec "$root/.venv/bin/python" -m "benchmarks.$name" "$@"
