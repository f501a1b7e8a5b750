#!/usr/bin/env bash
# The README's test command: bootstrap (idempotent), then the whole test suite.
# Without arguments, two sessions at once: the few real-process tests (marker
# "integration", one at a time), and beside them the deterministic tests on both cores
# (pytest-xdist) at the lowest priority (nice 19), so they take only the CPU the real
# processes leave (whose loop nodes run at SCHED_FIFO where permitted, their helpers at
# normal priority).  The real-process session's output follows the other's.  Arguments
# go to one plain pytest run instead.  Exit status is pytest's (the first failing
# session's); "no tests ran" (5) fails.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$root/scripts/bootstrap.sh"
cd "$root"

# The dashboard's browser tests (tests/dashboard/test_browser.py) drive a real browser:
# Debian's chromium and its chromedriver, from apt (pip has no browser, and Selenium must
# not download one).  Installed once; a later run finds them and skips this.
if [ ! -x /usr/bin/chromium ] || [ ! -x /usr/bin/chromedriver ]; then
  if [ "$(id -u)" -ne 0 ] || ! command -v apt-get >/dev/null; then
    echo "test.sh: error: the browser tests need /usr/bin/chromium and /usr/bin/chromedriver:" \
         "apt-get install chromium chromium-driver as root" >&2
    exit 1
  fi
  echo "test.sh: installing chromium and chromium-driver (apt) for the browser tests" >&2
  { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
      --no-install-recommends chromium chromium-driver >/dev/null; } || {
    echo "test.sh: error: apt-get could not install chromium chromium-driver" >&2
    exit 1
  }
fi

# The Foxglove client tests (tests/foxglove_bridge/test_client.py) drive the protocol's own
# client under Node.js: its packages from their lockfile, installed once.
bash "$root/scripts/node-client.sh"

run_pytest() {            # [nice -n N] pytest arguments
  local prefix=()
  if [ "${1:-}" = nice ]; then prefix=(nice -n "$3"); shift 3; fi
  set +e
  "${prefix[@]}" "$root/.venv/bin/python" -m pytest "$@"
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
# --durations: the slowest tests of each session, so the suite's time budget can be watched
real_log=$(mktemp)
trap 'rm -f "$real_log"' EXIT
# (no cache writes from the second session: the two would race on .pytest_cache)
run_pytest -m integration --durations=25 -p no:cacheprovider > "$real_log" 2>&1 &
real_pid=$!
status=0
echo "test.sh: the real-process tests run beside these; their output follows" >&2
run_pytest nice -n 19 -n 2 -m "not integration" --durations=25 || status=$?
real_status=0
wait "$real_pid" || real_status=$?
echo "test.sh: the real-process tests (marker integration):" >&2
cat "$real_log"
[ "$status" -ne 0 ] || status=$real_status
exit "$status"
