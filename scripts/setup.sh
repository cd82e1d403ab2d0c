# Setup shared by the README's two commands (scripts/study.sh, scripts/test.sh): the Rust
# toolchain on PATH, the Debian packages the build and the tests need (apt-get, only if missing),
# and the Python venv in .venv with tests/python/requirements.txt (pip, only if changed).
# Sourced, not run: the caller defines ROOT and a `stage NAME` function that announces a stage.
# Environment: PYTHON (default python3) makes the venv; QCAR_SKIP_SETUP=1 skips apt and pip;
# QCAR_PYTHON_ONLY="fmpy numpy" installs only those packages of the requirements file;
# QCAR_VENV_IN_BACKGROUND=1 sets the venv up beside what follows (then call `wait_for_venv`).
# After it: VPY is the venv's python, `install_python_module` builds the `qcar` Python module
# (python/, the sweep's native engine) into the venv, and `export_pyo3_settings` hands maturin's
# pyo3 settings to the cargo builds after it (one build of qcar and pyo3 for all of them).

# The Rust toolchain may be installed for this user only.
if ! command -v cargo >/dev/null 2>&1 && [ -f "$HOME/.cargo/env" ]; then
    # shellcheck disable=SC1091
    . "$HOME/.cargo/env"
fi

# ---------------------------------------------------------------- system packages
# libclang-dev: bindgen in the fmi-sys crate. libtbb12: the ecospy importer's native library.
APT_PACKAGES=(libclang-dev libtbb12)
APT_UPDATED=0

as_root() {
    if [ "$(id -u)" -eq 0 ]; then
        "$@"
    elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
        sudo "$@"
    else
        echo "need root (or password-less sudo) to run: $*" >&2
        return 1
    fi
}

apt_install() {
    if [ "$APT_UPDATED" -eq 0 ]; then
        as_root env DEBIAN_FRONTEND=noninteractive apt-get update -q
        APT_UPDATED=1
    fi
    as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "$@"
}

is_installed() {
    dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"
}

stage packages
if [ "${QCAR_SKIP_SETUP:-0}" = 1 ]; then
    echo "QCAR_SKIP_SETUP=1: not checking Debian packages"
elif ! command -v dpkg-query >/dev/null 2>&1; then
    echo "not a Debian system (no dpkg-query): assuming ${APT_PACKAGES[*]} are present"
else
    missing=()
    for p in "${APT_PACKAGES[@]}"; do
        is_installed "$p" || missing+=("$p")
    done
    if [ "${#missing[@]}" -gt 0 ]; then
        echo "installing: ${missing[*]}"
        apt_install "${missing[@]}"
    else
        echo "present: ${APT_PACKAGES[*]}"
    fi
fi

# ---------------------------------------------------------------- Python venv
VENV="$ROOT/.venv"
VPY="$VENV/bin/python"
REQ="$ROOT/tests/python/requirements.txt"
STAMP="$VENV/.qcar-requirements.sha256"

stage venv
# The venv, as a function: the test command runs it beside its first Rust stages.
setup_venv() {
    if [ "${QCAR_SKIP_SETUP:-0}" = 1 ]; then
        echo "QCAR_SKIP_SETUP=1: using $VENV as it is"
    else
        PYTHON=${PYTHON:-python3}
        if [ ! -x "$VPY" ]; then
            echo "creating $VENV with $PYTHON ($("$PYTHON" --version 2>&1))"
            if ! "$PYTHON" -m venv "$VENV"; then
                # Debian's own python3 needs python3-venv for ensurepip.
                rm -rf "$VENV"
                apt_install python3-venv
                "$PYTHON" -m venv "$VENV"
            fi
        fi
        want=$( (cat "$REQ"; "$VPY" --version) | sha256sum | cut -d' ' -f1)
        if [ -n "${QCAR_PYTHON_ONLY:-}" ]; then
            # A caller that needs only some of the packages (the study: fmpy and numpy) installs
            # those, at the versions of the one requirements file; the test command adds the rest.
            only=()
            for name in $QCAR_PYTHON_ONLY; do
                only+=("$(grep -i -E "^${name}([<>=!~ ]|$)" "$REQ")")
            done
            if [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$want" ]; then
                echo "requirements already installed ($(basename "$REQ") unchanged)"
            else
                "$VPY" -m pip install -q --disable-pip-version-check "${only[@]}"
            fi
        elif [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$want" ]; then
            echo "requirements already installed ($(basename "$REQ") unchanged)"
        else
            pip=("$VPY" -m pip install -q --disable-pip-version-check)
            # Everything but ecospy is required; ecospy (the cross-check importer) is best effort:
            # its test skips with the reason when the package is missing.
            grep -v -i '^ecospy' "$REQ" > "$VENV/.qcar-core-requirements.txt"
            "${pip[@]}" -r "$VENV/.qcar-core-requirements.txt"
            ecospy_line=$(grep -i '^ecospy' "$REQ" || true)
            if [ -n "$ecospy_line" ] && ! "${pip[@]}" "$ecospy_line"; then
                echo "warning: '$ecospy_line' did not install; the ecospy cross-check will be skipped" >&2
            else
                echo "$want" > "$STAMP"
            fi
        fi
    fi
    if [ -n "${QCAR_PYTHON_ONLY:-}" ]; then
        # The packages asked for, each imported (distribution names are the module names here).
        "$VPY" -c 'import importlib, sys
for name in sys.argv[1:]:
    print(name, importlib.import_module(name).__version__)' $QCAR_PYTHON_ONLY
    else
        "$VPY" -c 'import fmpy, numpy, scipy, pytest; print("fmpy", fmpy.__version__, "numpy", numpy.__version__, "scipy", scipy.__version__, "pytest", pytest.__version__)'
    fi
}
if [ "${QCAR_VENV_IN_BACKGROUND:-0}" = 1 ]; then
    # pip mostly waits for downloads: cargo fmt and clippy (which need no venv) go on meanwhile;
    # `wait_for_venv` shows its output and stops on its failure.
    VENV_LOG=$(mktemp "${TMPDIR:-/tmp}/qcar-venv.XXXXXX")
    (setup_venv) > "$VENV_LOG" 2>&1 &
    VENV_PID=$!
    echo "setting up $VENV in the background"
else
    setup_venv
fi

# Waits for a venv set up in the background (QCAR_VENV_IN_BACKGROUND=1) and shows its output.
wait_for_venv() {
    [ -n "${VENV_PID:-}" ] || return 0
    local status=0
    wait "$VENV_PID" || status=$?
    cat "$VENV_LOG"
    rm -f "$VENV_LOG"
    VENV_PID=
    if [ "$status" -ne 0 ]; then
        echo "setting up $VENV failed (exit status $status)" >&2
        return "$status"
    fi
}


# The `qcar` Python module (python/, PyO3) built by maturin in release and installed into the
# venv; it resolves the workspace's one feature set, so `cargo build --release` shares its build.
install_python_module() {
    VIRTUAL_ENV="$VENV" "$VENV/bin/maturin" develop --release --quiet \
        --manifest-path "$ROOT/python/Cargo.toml"
    "$VPY" -c 'import qcar; print("qcar module:", qcar.__file__)'
}

# The pyo3 settings maturin gave the cargo build it ran, for the cargo commands after it: pyo3's
# build scripts rerun when one of them changes, and pyo3 and the module would be compiled again,
# once for `cargo build --workspace` and once more for the next maturin run.
export_pyo3_settings() {
    local target=${CARGO_TARGET_DIR:-target} config
    config=$(ls -t "$target"/maturin/pyo3-config-*.txt 2>/dev/null | head -1 || true)
    if [ -z "$config" ]; then
        echo "no pyo3 configuration from maturin in $target/maturin: pyo3 will be compiled again" >&2
        return 0
    fi
    export PYO3_BUILD_EXTENSION_MODULE=1 PYO3_CONFIG_FILE="$(cd "$(dirname "$config")" && pwd)/$(basename "$config")"
    export PYO3_PYTHON="$VPY"
    PYO3_ENVIRONMENT_SIGNATURE=$("$VPY" -c "import platform, struct; v = platform.python_version_tuple(); print('%s-%s.%s-%dbit' % (platform.python_implementation().lower(), v[0], v[1], 8 * struct.calcsize('P')))")
    export PYO3_ENVIRONMENT_SIGNATURE
    echo "pyo3 settings: $PYO3_CONFIG_FILE, $PYO3_ENVIRONMENT_SIGNATURE"
}
