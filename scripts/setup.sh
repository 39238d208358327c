#!/usr/bin/env bash
# Installs the Debian packages msdm needs (only those missing), then
# configures and builds into ${BUILD_DIR:-build}. Sourced by demo.sh and test.sh.
set -euo pipefail

MSDM_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD_DIR="${BUILD_DIR:-$MSDM_ROOT/build}"
PACKAGES=(cmake g++ make libopenmesh-dev libeigen3-dev libceres-dev libfmt-dev doctest-dev
          libcgal-dev libcli11-dev nlohmann-json3-dev)

msdm_install_packages() {
  local missing=()
  for p in "${PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if ((${#missing[@]})); then
    echo "msdm: installing ${missing[*]}"
    local sudo=""
    [ "$(id -u)" -eq 0 ] || sudo="sudo"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
  fi
}

msdm_build() {
  cmake -S "$MSDM_ROOT" -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release "$@"
  cmake --build "$BUILD_DIR" -j"$(nproc)"
}
