#!/usr/bin/env bash
# The project's test command (README, `.ci/run`): sets up what it needs on a fresh Debian machine,
# then runs every check. Stops at the first failing stage and names it.
#
#   bash scripts/test.sh
#
# Stages: system packages, Python venv, cargo fmt, cargo clippy, rustdoc (no warnings), the `qcar`
# Python module (python/, maturin, into .venv), the release build, fmu-build (the QuarterCar and
# SkyhookController FMUs, the co-simulation .ssp archives), cargo test, pytest (tests/python on
# both cores: fmpy, ecospy, libcosimpy, fmucontainer, the co-simulations, the sweep's engines).
#
# One release build serves them all: the module, the binaries, fmu-build and the tests resolve one
# feature set (Cargo.toml: the dev-dependencies add no feature to qcar's graph), so qcar and its
# dependencies are compiled once; the tests add only their harnesses.
# Environment: PYTHON (default python3) makes the venv; QCAR_SKIP_SETUP=1 skips apt and pip.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$(pwd)

STAGES=(packages venv fmt clippy doc module build fmu test pytest)
STAGE_INDEX=0
CURRENT_STAGE=setup
START=$SECONDS

on_exit() {
    local status=$?
    # A venv still being set up in the background goes with the failed run.
    [ -z "${VENV_PID:-}" ] || kill "$VENV_PID" 2>/dev/null || true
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

# The venv is set up beside fmt, clippy and doc, which do not need it.
QCAR_VENV_IN_BACKGROUND=1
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

# The Python module first: maturin builds qcar and its dependencies in release with its pyo3
# settings; the cargo commands after it see the same settings, so none rebuilds pyo3 either.
CURRENT_STAGE=venv
echo
echo "==> venv, set up in the background since the start  ($((SECONDS - START)) s)"
wait_for_venv

stage module
install_python_module
export_pyo3_settings

# The rest of the release build (the cdylibs inside the FMUs, the qcar binary, fmu-build).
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

# The tests run optimized (the diagnosis tests calibrate and search on real simulations, which
# take minutes unoptimized), on the release build above.
stage test
cargo test --workspace --release

# ---------------------------------------------------------------- Python tests
# Both cores (pytest-xdist); a module's tests stay on one worker, so its fixtures run once.
stage pytest
"$VPY" -m pytest tests/python -q -n 2 --dist loadscope

CURRENT_STAGE=done
echo
echo "scripts/test.sh: all stages passed in $((SECONDS - START)) s"
