#!/usr/bin/env bash
# Sets up everything softarm needs on a Debian 12 machine, as root, idempotently:
# Debian packages (only the missing ones), the project virtualenv .venv, the C++
# build in build/ and the Python package installed into .venv. CI runs exactly
# this (through scripts/test.sh's README command), so it must stay complete.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
JOBS=${SOFTARM_JOBS:-$(nproc)}

say() { printf '\033[1m[setup]\033[0m %s\n' "$*"; }

# --- Debian packages -------------------------------------------------------
APT_PACKAGES=(
  build-essential cmake pkg-config git
  libeigen3-dev pybind11-dev libgtest-dev libbenchmark-dev libyaml-cpp-dev libcli11-dev
  liblcm-dev liblcm-bin liblcm-java libjchart2d-java libglib2.0-dev
  libsundials-dev default-jdk-headless libmodbus-dev
  iproute2 util-linux procps
  debootstrap dpkg-dev
)
missing=()
for p in "${APT_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  say "installing Debian packages: ${missing[*]}"
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  say "Debian packages present"
fi

# --- Python virtualenv -----------------------------------------------------
PYTHON=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  say "creating .venv with $($PYTHON --version)"
  if ! $PYTHON -m venv .venv 2>/dev/null; then
    rm -rf .venv
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3-venv python3-dev
    $PYTHON -m venv .venv
  fi
fi
VPY="$ROOT/.venv/bin/python"
"$VPY" -m pip install -q --disable-pip-version-check --upgrade pip >/dev/null
"$VPY" -m pip install -q --disable-pip-version-check -r python/requirements.txt
# Pinocchio, the same-run reference of `softarm bench` (PyPI `pin`, used from C++;
# ~80 MB download, 380 MB installed, ~3 min): installed so that its agreement
# test runs; SOFTARM_WITH_PINOCCHIO=0 skips it (the bench then says so).
if [ "${SOFTARM_WITH_PINOCCHIO:-1}" = 1 ]; then
  say "installing Pinocchio (python/requirements-pinocchio.txt) for the benchmark reference"
  "$VPY" -m pip install -q --disable-pip-version-check -r python/requirements-pinocchio.txt
fi

# --- C++ build (tests, benchmarks, apps) ------------------------------------
say "building C++ (build/, $JOBS jobs)"
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "$JOBS" -- --no-print-directory | grep -vE '^\[ *[0-9]+%\]|^Consolidate|^Scanning|^Built target|^Linking' || true
test -x build/softarm_tests

# --- Python package (pip drives CMake through scikit-build-core) ------------
say "installing the softarm Python package into .venv"
"$VPY" -m pip install -q --disable-pip-version-check --no-build-isolation \
  -Cbuild.tool-args=-j"$JOBS" .
"$VPY" -c "import softarm; print('[setup] softarm', softarm.__version__, 'ready')"
