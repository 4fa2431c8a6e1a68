#!/usr/bin/env bash
# Create (or bring up to date) the project's virtual environment: the pinned ROS 2
# Kilted wheels, numpy/scipy/filterpy/rosbags/matplotlib, the dev tools, and the four
# flexlink packages in editable mode. Idempotent: a second run with unchanged inputs
# only checks a stamp and returns.
#
#   scripts/setup_env.sh            # uses python3.11, venv in ./.venv
#   PYTHON=python3.11 FLEXLINK_VENV=/path/venv scripts/setup_env.sh
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="${FLEXLINK_VENV:-$root/.venv}"
python="${PYTHON:-python3.11}"
pip_version="26.3"
packages=(flexlink_msgs_py flexlink_sim flexlink_estimation flexlink_control)

inputs_hash() {
  (cd "$root" && cat requirements.lock scripts/setup_env.sh \
     src/*/setup.py src/*/setup.cfg src/*/package.xml examples/*/pyproject.toml) | sha256sum | cut -d' ' -f1
}

stamp="$venv/.flexlink-setup"
want="$(inputs_hash)"
if [[ -f "$stamp" && "$(cat "$stamp")" == "$want" && -x "$venv/bin/python" ]]; then
  echo "setup_env: $venv is up to date"
  exit 0
fi

if ! command -v "$python" >/dev/null 2>&1; then
  echo "setup_env: '$python' not found; set PYTHON to a Python 3.11 interpreter" >&2
  exit 1
fi
if ! "$python" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))'; then
  echo "setup_env: the ROS 2 Kilted wheels need Python 3.11; '$python' is $("$python" --version 2>&1)" >&2
  exit 1
fi

echo "setup_env: building $venv"
[[ -x "$venv/bin/python" ]] || "$python" -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check "pip==$pip_version"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$root/requirements.lock"
editables=()
for p in "${packages[@]}"; do editables+=(-e "$root/src/$p"); done
# the example controller plugin (docs/writing_a_controller.md): the tests run it
for p in "$root"/examples/*/pyproject.toml; do editables+=(-e "$(dirname "$p")"); done
# compat: a plain path entry per package (as a colcon --symlink-install workspace
# imports), no import hook; 'lenient' installs a finder hook and still warns. setuptools
# calls compat transitional in a 14-line warning per package: silenced here, by its text.
PYTHONWARNINGS="ignore:Compat editable installs" \
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation \
  --config-settings editable_mode=compat "${editables[@]}"
"$venv/bin/python" -m pip check
# compile the numba kernels once into their cache, so no node compiles them at start-up
"$venv/bin/python" -m flexlink_control.suite.warm_kernels
echo "$want" > "$stamp"
echo "setup_env: ready ($("$venv/bin/python" --version), $("$venv/bin/python" -m pip --version | cut -d' ' -f1-2))"
