#!/usr/bin/env bash
# The whole test suite, lint first. Sets up .venv on first use. Extra arguments go to pytest.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
"$root/scripts/setup_venv.sh"
"$root/scripts/setup_browser.sh" || true  # best effort: the browser test skips without it
cd "$root"
echo "run_tests: ruff check (ruff.toml)" >&2
"$root/.venv/bin/ruff" check --quiet src tests bench scripts
exec "$root/.venv/bin/python" -m pytest "$@"
