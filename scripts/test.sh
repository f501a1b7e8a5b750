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
# --durations: the slowest tests of each phase, so the suite's time budget can be watched
status=0
run_pytest -n 2 -m "not integration" --durations=25 || status=$?
run_pytest -m integration --durations=25 || { code=$?; [ "$status" -ne 0 ] || status=$code; }
exit "$status"
