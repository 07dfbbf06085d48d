#!/usr/bin/env bash
# Sets up a fresh Debian 12 machine and runs pfollow's whole test suite (the README's test command).
# Builds the tests, examples and benchmarks (so that they all compile), then runs CTest.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/install-deps.sh
jobs=$(nproc 2>/dev/null || echo 2)
cmake --preset dev
cmake --build --preset dev -j "${jobs}"
ctest --preset dev -j "${jobs}"
