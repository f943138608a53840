#!/usr/bin/env bash
# Create (or reuse) the pinned virtual environment for one Blender line.
#   scripts/setup_env.sh 5.0   -> .venv/bpy-5.0   (prints the venv's python path on the last line)
# The venv is rebuilt whenever its requirements file changes (a hash is kept inside the venv).
set -euo pipefail
line="${1:-5.0}"
root="$(cd "$(dirname "$0")/.." && pwd)"
req="$root/requirements/bpy-$line.txt"
[ -f "$req" ] || { echo "setup_env: no requirements file for Blender line '$line' ($req)" >&2; exit 2; }
venv="$root/.venv/bpy-$line"
python="${PYTHON:-python3.11}"
command -v "$python" >/dev/null || python=python3
stamp="$(cat "$root/requirements/test-common.txt" "$req" | sha256sum | cut -d' ' -f1)"
if [ ! -f "$venv/.stamp" ] || [ "$(cat "$venv/.stamp")" != "$stamp" ]; then
  echo "setup_env: building $venv" >&2
  rm -rf "$venv"
  "$python" -m venv "$venv"
  "$venv/bin/python" -m pip install --quiet --upgrade pip >&2
  (cd "$root/requirements" && "$venv/bin/python" -m pip install --quiet -r "bpy-$line.txt") >&2
  echo "$stamp" > "$venv/.stamp"
fi
echo "$venv/bin/python"
