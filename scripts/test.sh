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
tiers=()
if [[ "${1:-}" == "--quick" ]]; then
  shift
  tiers=(-m "not process and not realtime")
fi
echo "== pytest"
set +e
"$py" -m pytest -n "${FLEXLINK_TEST_WORKERS:-auto}" --dist loadgroup --durations=25 "${tiers[@]}" "$@"
rc=$?
set -e
if [[ $rc -eq 5 ]]; then
  # pytest's "no tests collected": a test command that tests nothing has failed.
  echo "test.sh: pytest collected no tests" >&2
  exit 1
fi
exit $rc
