#!/usr/bin/env bash
# The README's test command: bootstrap (idempotent), then the whole test suite.
# Extra arguments go to pytest.  Exit status is pytest's; "no tests ran" (5) fails.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$root/scripts/bootstrap.sh"
cd "$root"
set +e
"$root/.venv/bin/python" -m pytest "$@"
status=$?
set -e
if [ "$status" -eq 5 ]; then
  echo "test.sh: pytest collected no tests: failing" >&2
  exit 1
fi
exit "$status"
