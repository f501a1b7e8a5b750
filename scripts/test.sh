#!/usr/bin/env bash
# The README's test command: bootstrap (idempotent), then the whole test suite.
# Without arguments: the deterministic tests on both cores (pytest-xdist), then the few
# real-process tests (marker "integration") alone, so nothing else competes with their
# loops.  Arguments go to one plain pytest run instead.  Exit status is pytest's (the
# first failing phase's); "no tests ran" (5) fails.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$root/scripts/bootstrap.sh"
cd "$root"

run_pytest() {
  set +e
  "$root/.venv/bin/python" -m pytest "$@"
  local status=$?
  set -e
  if [ "$status" -eq 5 ]; then
    echo "test.sh: pytest collected no tests: failing" >&2
    return 1
  fi
  return "$status"
}

if [ "$#" -gt 0 ]; then
  run_pytest "$@"
  exit $?
fi
status=0
run_pytest -n 2 -m "not integration" || status=$?
run_pytest -m integration || { code=$?; [ "$status" -ne 0 ] || status=$code; }
exit "$status"
