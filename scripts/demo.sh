#!/usr/bin/env bash
# The demo:  scripts/demo.sh [--samples N]
# Sets up (or reuses) the pinned Blender 5.0 venv (scripts/setup_env.sh), then runs scripts/demo.py: builds the
# extension zip, installs it into a temporary Blender user directory with the bpy module, and, through the installed
# extension, measures the core on S² and SO(3), runs Fit Rotations on a demo scene (sparse keyed poses, noisy capture
# on bones) and the geometry operators on the three Figure 2 scenes, rendered with Cycles on the CPU. It prints what
# it measured; the numbers go to out/demo/demo.json, the scenes to out/demo/*.blend, the pictures to docs/images/.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
py="$("$root/scripts/setup_env.sh" 5.0 | tail -n 1)"
exec "$py" "$root/scripts/demo.py" "$@"
