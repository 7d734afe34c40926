#!/usr/bin/env bash
# README command (2): set up, build, then run the whole test suite through ctest.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/setup.sh"
build_dir=${KUDAKU_BUILD_DIR:-$root/build}
cd "$build_dir"
exec ctest --output-on-failure --parallel "$(nproc 2>/dev/null || echo 2)" "$@"
