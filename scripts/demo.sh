#!/usr/bin/env bash
# README command (1): set up, build, then run the default scene (the paper's drop test) offline
# with a progress display and a summary. Extra arguments go to kudaku-sim, e.g. --duration 2.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/setup.sh"
build_dir=${KUDAKU_BUILD_DIR:-$root/build}
exec "$build_dir/server/app/kudaku-sim" "$root/config/scenes/drop.yaml" "$@"
