#!/usr/bin/env bash
# The project's test command: set up the environment, then lint, type-check and test.
#   scripts/test.sh                 # everything (what CI runs), on every core (pytest-xdist)
#   scripts/test.sh --quick         # the quick loop: the unit and ros tiers (docs/testing.md)
#   scripts/test.sh -k energy       # extra arguments go to pytest
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
"$root/scripts/setup_env.sh"
py="${FLEXLINK_VENV:-$root/.venv}/bin/python"

echo "== ruff check";  "$py" -m ruff check .
echo "== ruff format"; "$py" -m ruff format --check .
echo "== mypy";        "$py" -m mypy
echo "== lint-imports"; "$(dirname "$py")/lint-imports"
quick=0
tiers=(-m "not machine")
if [[ "${1:-}" == "--quick" ]]; then
  shift
  quick=1
  tiers=(-m "not process and not realtime and not machine")
fi
echo "== pytest"
set +e
"$py" -m pytest -n "${FLEXLINK_TEST_WORKERS:-auto}" --dist loadgroup --durations=25 "${tiers[@]}" "$@"
rc=$?
machine_rc=5
if [[ $quick -eq 0 ]]; then
  # the tests that load the whole machine, alone: no other test shares their load
  echo "== pytest: the machine-loading tests, alone"
  "$py" -m pytest -p no:xdist --durations=5 -m machine "$@"
  machine_rc=$?
fi
set -e
if [[ $rc -eq 5 && $machine_rc -eq 5 ]]; then
  # pytest's "no tests collected": a test command that tests nothing has failed.
  echo "test.sh: pytest collected no tests" >&2
  exit 1
fi
for code in $rc $machine_rc; do
  if [[ $code -ne 0 && $code -ne 5 ]]; then
    exit "$code"
  fi
done
exit 0
