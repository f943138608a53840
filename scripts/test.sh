#!/usr/bin/env bash
# THE test command:  scripts/test.sh [extra pytest arguments]
#
# Sets up (or reuses) the pinned venvs for Blender 5.0 and 4.2 (scripts/setup_env.sh), then runs
# `python -m pytest -q tests` in each -- core tests and Blender tests (bpy module) -- in parallel, each with its own
# log, JUnit XML and temp dir under out/test/. Exits non-zero if either run fails, crashes, or collects no tests.
# The last line is the sum over both runs: "N passed, N failed".
# Override the Blender lines with MANIFOLD_BEZIER_TEST_LINES="5.0" (space-separated).
set -uo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
read -r -a lines <<< "${MANIFOLD_BEZIER_TEST_LINES:-5.0 4.2}"
out="$root/out/test"
mkdir -p "$out"
start=$SECONDS

# 1. venvs (in parallel: each takes about a minute from scratch, nothing when reused)
declare -A setup_pid
for line in "${lines[@]}"; do
  scripts/setup_env.sh "$line" > "$out/setup-$line.log" 2>&1 &
  setup_pid[$line]=$!
done
declare -A py
for line in "${lines[@]}"; do
  if ! wait "${setup_pid[$line]}"; then
    echo "test.sh: setting up the Blender $line venv failed; log $out/setup-$line.log:" >&2
    tail -n 30 "$out/setup-$line.log" >&2
    exit 2
  fi
  py[$line]="$(tail -n 1 "$out/setup-$line.log")"
done
echo "test.sh: venvs ready in $((SECONDS - start)) s"

# 2. pytest in every venv (in parallel; outputs shown one after the other)
export MANIFOLD_BEZIER_REQUIRE_BPY=1 CI="${CI:-}" PYTHONDONTWRITEBYTECODE=1
declare -A test_pid
for line in "${lines[@]}"; do
  rm -f "$out/junit-$line.xml"
  "${py[$line]}" -m pytest -q tests -p no:cacheprovider \
      --junitxml="$out/junit-$line.xml" -o junit_suite_name="bpy-$line" \
      --basetemp="$out/tmp-$line" "$@" > "$out/pytest-$line.log" 2>&1 &
  test_pid[$line]=$!
done

total_passed=0
total_failed=0
status=0
for line in "${lines[@]}"; do
  wait "${test_pid[$line]}"
  rc=$?
  echo "=== Blender $line: $("${py[$line]}" -c 'import importlib.metadata as m, sys; print("bpy", m.version("bpy"), "| numpy", m.version("numpy"), "| Python", sys.version.split()[0])' 2>/dev/null) ==="
  cat "$out/pytest-$line.log"
  counts="$(python3 - "$out/junit-$line.xml" <<'EOF'
import sys, xml.etree.ElementTree as ET
try:
    root = ET.parse(sys.argv[1]).getroot()
except (OSError, ET.ParseError):
    sys.exit(1)
suites = [root] if root.tag == "testsuite" else root.findall("testsuite")
n = lambda key: sum(int(s.get(key, 0)) for s in suites)
failed = n("failures") + n("errors")
print(n("tests") - failed - n("skipped"), failed, n("skipped"))
EOF
)" || counts=""
  if [ -z "$counts" ]; then
    echo "test.sh: Blender $line: pytest exited $rc without a JUnit report (crashed?); counted as 1 failure"
    passed=0 failed=1 skipped=0
  else
    read -r passed failed skipped <<< "$counts"
  fi
  if [ "$rc" -eq 5 ]; then
    echo "test.sh: Blender $line: pytest collected no tests (exit 5); that is a failure"
    failed=$((failed + 1))
  elif [ "$rc" -ne 0 ] && [ "$failed" -eq 0 ]; then
    echo "test.sh: Blender $line: pytest exited $rc; counted as 1 failure"
    failed=1
  fi
  [ "$rc" -ne 0 ] && status=1
  echo "Blender $line: $passed passed, $failed failed, $skipped skipped"
  total_passed=$((total_passed + passed))
  total_failed=$((total_failed + failed))
done
echo "test.sh: done in $((SECONDS - start)) s (logs and JUnit XML in ${out#"$root"/}/)"
echo "$total_passed passed, $total_failed failed"
exit "$status"
