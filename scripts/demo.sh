#!/usr/bin/env bash
# The demo:  scripts/demo.sh
# Sets up (or reuses) the pinned Blender 5.0 venv (scripts/setup_env.sh), then runs scripts/demo.py: builds the
# extension zip, installs it into a temporary Blender user directory with the bpy module, and fits splines on S²
# and SO(3) through the installed extension, printing what it measured (also written to out/demo/demo.json).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
py="$("$root/scripts/setup_env.sh" 5.0 | tail -n 1)"
exec "$py" "$root/scripts/demo.py" "$@"
