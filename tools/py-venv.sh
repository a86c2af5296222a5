#!/usr/bin/env bash
# Creates (once) the Python venv with the independent decoders the tests cross-check against:
# mcap and mcap-ros2-support. Prints the venv's python. Safe to call from parallel tests.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
venv="${FOOTFALL_PY_VENV:-$root/target/py-venv}"
mkdir -p "$(dirname "$venv")"
exec 9>"$venv.lock"
flock 9
if [ ! -f "$venv/.ready" ]; then
  rm -rf "$venv"
  python3 -m venv "$venv" >&2
  "$venv/bin/pip" install --quiet --disable-pip-version-check -r "$root/tools/requirements.txt" >&2
  touch "$venv/.ready"
fi
echo "$venv/bin/python"
