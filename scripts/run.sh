#!/usr/bin/env bash
# The README's main-job command: bootstrap (idempotent), then run the stack on
# Example 1.  Extra arguments go to `nftsmc simulate` (e.g. --example 2).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$root/scripts/bootstrap.sh"
exec "$root/.venv/bin/nftsmc" simulate "$@"
