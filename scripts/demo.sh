#!/usr/bin/env bash
# Sets up a fresh Debian 12 machine, builds the follower binaries and runs the main job: the default
# scenario set of both papers on the simulated world (a few minutes on 2 cores):
#   stereo_follower scenario all      paper 1: LUT calibration of both cameras, Table I, following a person
#   rgbd_follower scenario follow-rgbd  paper 2: identity and re-identification among distractors, following
#   tune_wheel_pid                    paper 2, Sec. 4.2: the wheel motor identified and its PID tuned
# Tables go to the terminal; CSV logs and PNG plots to demo_out/ (or --out DIR).
# Options: --out DIR, --seed N, --quick (coarse 40 px calibration grid, short runs).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
out=demo_out
seed=1
quick=0
while [ "$#" -gt 0 ]; do
  case "$1" in
    --out) out="${2:?--out needs a directory}"; shift 2 ;;
    --seed) seed="${2:?--seed needs a number}"; shift 2 ;;
    --quick) quick=1; shift ;;
    -h|--help) sed -n '2,8p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "demo.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
bash scripts/install-deps.sh
jobs=$(nproc 2>/dev/null || echo 2)
cmake --preset dev
cmake --build --preset dev -j "${jobs}" --target stereo_follower rgbd_follower tune_wheel_pid
stereo_args=()
rgbd_args=()
if [ "${quick}" -eq 1 ]; then
  stereo_args+=(--grid-step 40 --duration-s 20)
  rgbd_args+=(--short)
fi
echo "== paper 1: stereo_follower scenario all"
./build/dev/examples/stereo_follower scenario all --seed "${seed}" --out "${out}/stereo" "${stereo_args[@]}"
echo "== paper 2: rgbd_follower scenario follow-rgbd"
./build/dev/examples/rgbd_follower scenario follow-rgbd --seed "${seed}" --out "${out}/rgbd" "${rgbd_args[@]}"
echo "== paper 2, Sec. 4.2: tune_wheel_pid on the shipped wheel-motor log"
mkdir -p "${out}/wheel"
./build/dev/examples/tune_wheel_pid --out "${out}/wheel"
echo "== plots and CSV logs: ${out}/stereo, ${out}/rgbd and ${out}/wheel"
ls "${out}/stereo"/*.png "${out}/stereo"/*.jpg "${out}/rgbd"/*.png "${out}/wheel"/*.png 2>/dev/null || true
