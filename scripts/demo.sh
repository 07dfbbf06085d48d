#!/usr/bin/env bash
# Sets up a fresh Debian 12 machine, builds pfollow's examples and runs the main job: paper 1's
# pipeline end to end on generated images (LUT calibration of two cameras, colour learning,
# tracking, triangulation). Extra arguments go to the example.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/install-deps.sh
jobs=$(nproc 2>/dev/null || echo 2)
cmake --preset dev
cmake --build --preset dev -j "${jobs}" --target stereo_demo
./build/dev/examples/stereo_demo "$@"
