# Setup shared by the README's two commands (scripts/study.sh, scripts/test.sh): the Rust
# toolchain on PATH, the Debian packages the build and the tests need (apt-get, only if missing),
# and the Python venv in .venv with tests/python/requirements.txt (pip, only if changed).
# Sourced, not run: the caller defines ROOT and a `stage NAME` function that announces a stage.
# Environment: PYTHON (default python3) makes the venv; QCAR_SKIP_SETUP=1 skips apt and pip.
# After it: VPY is the venv's python, and `install_python_module` builds the `qcar` Python module
# (python/, the sweep's native engine) into the venv (call it after `cargo build --release`: it
# reuses that build).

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
    if [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$want" ]; then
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
"$VPY" -c 'import fmpy, numpy, scipy, pytest; print("fmpy", fmpy.__version__, "numpy", numpy.__version__, "scipy", scipy.__version__, "pytest", pytest.__version__)'


# The `qcar` Python module (python/, PyO3) built by maturin and installed into the venv; after a
# release build of the workspace only the module's own crate is linked again (seconds).
install_python_module() {
    VIRTUAL_ENV="$VENV" "$VENV/bin/maturin" develop --release --quiet \
        --manifest-path "$ROOT/python/Cargo.toml"
    "$VPY" -c 'import qcar; print("qcar module:", qcar.__file__)'
}
