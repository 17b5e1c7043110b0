#!/usr/bin/env bash
# Build the package with colcon in a throw-away workspace, as a Jazzy user would, and check that
# every executable is where `ros2 run ccdmp_ros <exe>` looks: install/ccdmp_ros/lib/ccdmp_ros/<exe>.
# Then `colcon test` runs the suite there (pytest, as setup.py declares) and `colcon test-result` must
# show every test of it run and none failed. COLCON_PYTEST_ARGS (pytest arguments, for example one test
# file) narrows what colcon runs; unset, it is the whole suite.
set -euo pipefail
venv=$(cd "${1:-.venv}" && pwd)
src=$(cd "$(dirname "$0")/.." && pwd)
ws=$(mktemp -d)
trap 'rm -rf "$ws"' EXIT
mkdir -p "$ws/src"
# a clean copy of the tracked files (no venv, no build output)
git -C "$src" ls-files -z | (cd "$src" && xargs -0 cp --parents -t "$ws/src/" 2>/dev/null) || \
  (cd "$src" && git ls-files | while read -r f; do mkdir -p "$ws/src/$(dirname "$f")"; cp "$f" "$ws/src/$f"; done)
cd "$ws"
export PATH="$venv/bin:$PATH"
colcon=("$venv/bin/colcon")
"${colcon[@]}" build --packages-select ccdmp_ros > "$ws/colcon.log" 2>&1 || { cat "$ws/colcon.log"; exit 1; }
prefix="$ws/install/ccdmp_ros"
status=0
for exe in ccdmp leader_tracker ccdmp_node ccdmp_learner; do
  if [ -x "$prefix/lib/ccdmp_ros/$exe" ]; then echo "ok: lib/ccdmp_ros/$exe"; else echo "MISSING: lib/ccdmp_ros/$exe"; status=1; fi
done
for f in share/ccdmp_ros/package.xml share/ament_index/resource_index/packages/ccdmp_ros \
         share/ccdmp_ros/config/handover.yaml share/ccdmp_ros/config/wiping.yaml \
         share/ccdmp_ros/config/two_arms.yaml share/ccdmp_ros/launch/handover.launch.py \
         share/ccdmp_ros/launch/wiping.launch.py share/ccdmp_ros/launch/two_arms.launch.py; do
  if [ -f "$prefix/$f" ]; then echo "ok: $f"; else echo "MISSING: $f"; status=1; fi
done
# the installed command line runs from the install space
site=$(ls -d "$prefix"/lib/python3*/site-packages)
if PYTHONPATH="$site" "$prefix/lib/ccdmp_ros/ccdmp" --help > /dev/null; then echo "ok: installed ccdmp --help"; else echo "FAILED: installed ccdmp --help"; status=1; fi

# colcon test: pytest in the package's folder of the workspace, with the venv's python (colcon's own).
# Nothing may leave this machine: localhost-only discovery, a domain of our own, logs in the workspace.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
export ROS_LOG_DIR="$ws/ros-log"
export PYTHONDONTWRITEBYTECODE=1
read -r -a selection <<< "${COLCON_PYTEST_ARGS:-}"
expected=$(cd "$ws/src" && "$venv/bin/python" -m pytest --collect-only -q -p no:cacheprovider "${selection[@]}" | tail -n 1 |
           sed -n 's/^\([0-9][0-9]*\) tests\{0,1\} collected.*/\1/p')
echo "the selection (${COLCON_PYTEST_ARGS:-the whole suite}) has ${expected:-no} tests"
pytest_args=()
[ ${#selection[@]} -gt 0 ] && pytest_args=(--pytest-args "${selection[@]}")
if ! "${colcon[@]}" test --packages-select ccdmp_ros --return-code-on-test-failure "${pytest_args[@]}" \
       --event-handlers console_cohesion+ > "$ws/colcon-test.log" 2>&1; then
  cat "$ws/colcon-test.log"
  echo "FAILED: colcon test"
  status=1
fi
result=$("${colcon[@]}" test-result --verbose --test-result-base build/ccdmp_ros 2>&1) || status=1
echo "$result"
summary=$(echo "$result" | sed -n \
  's/^Summary: \([0-9]*\) tests\{0,1\}, \([0-9]*\) errors\{0,1\}, \([0-9]*\) failures\{0,1\}, \([0-9]*\) skipped$/\1 \2 \3 \4/p')
read -r tests errors failures skipped <<< "${summary:-0 0 0 0}"
if [ -z "$expected" ] || [ "$tests" -eq 0 ] || [ "$tests" -ne "$expected" ]; then
  echo "FAILED: colcon test ran $tests tests, the suite has ${expected:-no} tests"
  status=1
fi
echo "colcon: $((tests - errors - failures - skipped)) passed, $((errors + failures)) failed, $skipped skipped"
exit $status
