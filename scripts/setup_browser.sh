#!/usr/bin/env bash
# Best effort: Debian's chromium for the live view's browser test (tests/session_view/test_view_browser.py),
# driven there by Playwright from PyPI. A no-op when /usr/bin/chromium exists; never fatal: where
# it cannot install (not root, no apt-get, no archive) it says so and the test skips saying why.
set -u
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
log="$root/.venv.browser.log"
[ -x /usr/bin/chromium ] && exit 0
skip() { echo "setup_browser: $1; the browser test will be skipped" >&2; exit 0; }
command -v apt-get >/dev/null 2>&1 || skip "no apt-get to install Debian's chromium"
[ "$(id -u)" = 0 ] || skip "not root: cannot apt-get install chromium (sudo apt-get install chromium)"
echo "setup_browser: installing Debian's chromium (apt-get; output: $log)" >&2
export DEBIAN_FRONTEND=noninteractive
if ! { timeout 600 apt-get update -q && timeout 900 apt-get install -y -q --no-install-recommends chromium; } >"$log" 2>&1; then
    skip "apt-get could not install chromium (see $log)"
fi
[ -x /usr/bin/chromium ] || skip "chromium installed but /usr/bin/chromium is missing"
exit 0
