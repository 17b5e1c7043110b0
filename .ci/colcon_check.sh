#!/usr/bin/env bash
# Build the package with colcon in a throw-away workspace, as a Jazzy user would, and check that
# every executable is where `ros2 run ccdmp_ros <exe>` looks: install/ccdmp_ros/lib/ccdmp_ros/<exe>.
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
PATH="$venv/bin:$PATH" "$venv/bin/colcon" build --packages-select ccdmp_ros > "$ws/colcon.log" 2>&1 || { cat "$ws/colcon.log"; exit 1; }
prefix="$ws/install/ccdmp_ros"
status=0
for exe in ccdmp leader_tracker ccdmp_node ccdmp_learner; do
  if [ -x "$prefix/lib/ccdmp_ros/$exe" ]; then echo "ok: lib/ccdmp_ros/$exe"; else echo "MISSING: lib/ccdmp_ros/$exe"; status=1; fi
done
for f in share/ccdmp_ros/package.xml share/ament_index/resource_index/packages/ccdmp_ros \
         share/ccdmp_ros/config/handover.yaml share/ccdmp_ros/config/wiping.yaml; do
  if [ -f "$prefix/$f" ]; then echo "ok: $f"; else echo "MISSING: $f"; status=1; fi
done
# the installed command line runs from the install space
site=$(ls -d "$prefix"/lib/python3*/site-packages)
if PYTHONPATH="$site" "$prefix/lib/ccdmp_ros/ccdmp" --help > /dev/null; then echo "ok: installed ccdmp --help"; else echo "FAILED: installed ccdmp --help"; status=1; fi
exit $status
