#!/usr/bin/env bash
# The README's main-job command: bootstrap (idempotent), then run the stack on
# Example 1: plant, observer and controller as three processes, realtime, 10 s.
# Extra arguments go to `nftsmc run` (e.g. --example 2, --mode lockstep).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$root/scripts/bootstrap.sh"
exec "$root/.venv/bin/nftsmc" run "$@"
