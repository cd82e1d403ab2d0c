#!/usr/bin/env bash
# The project's test command (README, `.ci/run`): sets up what it needs on a fresh Debian machine,
# then runs every check. Stops at the first failing stage and names it.
#
#   bash scripts/test.sh
#
# Stages: system packages, Python venv, cargo fmt, cargo clippy, rustdoc (no warnings), cargo
# test, release build,
# fmu-build (the QuarterCar and SkyhookController FMUs, the co-simulation .ssp archives),
# the `qcar` Python module (python/, maturin, into .venv), pytest (tests/python: fmpy, ecospy,
# libcosimpy, fmucontainer, the co-simulations, the sweep's two engines).
# Environment: PYTHON (default python3) makes the venv; QCAR_SKIP_SETUP=1 skips apt and pip.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$(pwd)

STAGES=(packages venv fmt clippy doc test build fmu module pytest)
STAGE_INDEX=0
CURRENT_STAGE=setup
START=$SECONDS

on_exit() {
    local status=$?
    if [ "$status" -ne 0 ]; then
        echo
        echo "scripts/test.sh: FAILED at stage '$CURRENT_STAGE' (exit status $status) after $((SECONDS - START)) s" >&2
    fi
}
trap on_exit EXIT

stage() {
    CURRENT_STAGE=$1
    STAGE_INDEX=$((STAGE_INDEX + 1))
    echo
    echo "==> [$STAGE_INDEX/${#STAGES[@]}] $1  ($((SECONDS - START)) s)"
}

# shellcheck source=scripts/setup.sh
. "$ROOT/scripts/setup.sh"

# ---------------------------------------------------------------- Rust
stage fmt
cargo fmt --all -- --check

stage clippy
cargo clippy --workspace --all-targets -- -D warnings

# The API documentation builds without a warning (a broken or ambiguous link fails it); the
# dependencies' metadata is clippy's.
stage doc
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --workspace

# The tests run optimized: the diagnosis tests calibrate and search on real simulations, which
# take minutes unoptimized. The release build after them reuses every dependency.
stage test
cargo test --workspace --release

# One release build of the whole workspace (the cdylib inside the FMUs, the qcar binary and
# fmu-build); fmu-build then finds everything up to date.
stage build
cargo build --release --workspace

stage fmu
# The workspace build's own fmu-build binary: `cargo run -p fmu-build` would resolve the features
# of fmu-build alone, rebuild qcar and its dependencies that way, and fmu-build's workspace build
# would then rebuild them back (two release builds for nothing, minutes on two cores).
"${CARGO_TARGET_DIR:-target}/release/fmu-build"
FMU_DIR="${CARGO_TARGET_DIR:-target}/fmu"
ls -l "$FMU_DIR"/QuarterCar-fmi{2,3}.fmu "$FMU_DIR"/SkyhookController-fmi{2,3}.fmu \
    "$FMU_DIR"/QuarterCarSkyhook-fmi{2,3}.ssp

# The sweep's native engine; reuses the release build above.
stage module
install_python_module

# ---------------------------------------------------------------- Python tests
stage pytest
"$VPY" -m pytest tests/python -q

CURRENT_STAGE=done
echo
echo "scripts/test.sh: all stages passed in $((SECONDS - START)) s"
