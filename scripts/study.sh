#!/usr/bin/env bash
# The project's main job (README quick start): the paper's study, new car against the same car
# after 200 000 km, run through the QuarterCar FMU with fmpy and analysed by `qcar study-report`.
# Sets up what it needs on a fresh Debian machine, builds, simulates, writes out/study/report.md.
#
#   bash scripts/study.sh [--seed N] [--short]
#
# Options go to scripts/study.py (--seed: the road's random phases; --short: a quick version).
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$(pwd)
START=$SECONDS
STAGE_INDEX=0
stage() {
    STAGE_INDEX=$((STAGE_INDEX + 1))
    echo
    echo "==> [$STAGE_INDEX/5] $1  ($((SECONDS - START)) s)"
}

# The study needs only fmpy and numpy of the Python packages (the test command installs the rest),
# set up beside the build, which does not need them.
QCAR_PYTHON_ONLY=${QCAR_PYTHON_ONLY-fmpy numpy}
QCAR_VENV_IN_BACKGROUND=1
# A venv still being set up in the background goes with a failed run.
trap '[ -z "${VENV_PID:-}" ] || kill "$VENV_PID" 2>/dev/null || true' EXIT
# shellcheck source=scripts/setup.sh
. "$ROOT/scripts/setup.sh"

stage build
cargo build --release --workspace
# The workspace build's own fmu-build binary: `cargo run -p fmu-build` would resolve fmu-build's
# features alone and build qcar and its dependencies again (minutes on two cores).
"${CARGO_TARGET_DIR:-target}/release/fmu-build"

echo
echo "==> venv, set up in the background since the start  ($((SECONDS - START)) s)"
wait_for_venv

stage simulate
SIM_START=$SECONDS
"$VPY" scripts/study.py --out out/study/runs "$@"

stage report
target/release/qcar study-report --runs out/study/runs --out out/study
echo
echo "scripts/study.sh: study done in $((SECONDS - SIM_START)) s after the build: out/study/report.md"
