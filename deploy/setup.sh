#!/usr/bin/env bash
# Installs every Debian package that Stevedore's build, tests and benchmarks need, then
# configures and builds. Idempotent and non-interactive: a second run only rebuilds what changed.
#   deploy/setup.sh            install + configure + build (build/ , Release)
#   deploy/setup.sh --deps     install packages only
# Only Debian packages; nothing is downloaded at build or run time.
set -euo pipefail

here=$(cd "$(dirname "$0")/.." && pwd)
build_dir=${STEVEDORE_BUILD_DIR:-$here/build}

packages=(
  build-essential cmake ninja-build ccache pkg-config git dpkg-dev file debootstrap
  libeigen3-dev libpcl-dev libopencv-dev libceres-dev libopenmpi-dev
  libmodbus-dev libaravis-dev aravis-tools
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler
  libgtest-dev libgmock-dev libbenchmark-dev
  clang libclang-rt-14-dev clang-format openssl systemd
  nlohmann-json3-dev libyaml-cpp-dev libpng-dev
  python3 python3-grpcio python3-protobuf python3-pymodbus python3-serial-asyncio
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${#missing[@]} Debian packages: ${missing[*]}"
  sudo_cmd=()
  [ "$(id -u)" -ne 0 ] && sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends \
    "${missing[@]}" >/dev/null
else
  echo "setup: all ${#packages[@]} Debian packages present"
fi

[ "${1:-}" = "--deps" ] && exit 0

launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
# STEVEDORE_WERROR=ON (CI) makes every warning of our own targets an error.
cmake -S "$here" -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE="${STEVEDORE_BUILD_TYPE:-Release}" \
  -DSTEVEDORE_WERROR="${STEVEDORE_WERROR:-OFF}" "${launcher[@]}" >/dev/null
cmake --build "$build_dir" --parallel "$(nproc)"
echo "setup: built in $build_dir"
