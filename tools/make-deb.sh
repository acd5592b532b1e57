#!/usr/bin/env bash
# Builds the Debian package: build/stevedore_<version>_<arch>.deb (docs/install.md).
#   tools/make-deb.sh            the build in build/ (configured and built as needed)
#   BUILD_DIR=DIR tools/make-deb.sh
# The version is CMake's project(VERSION), the one `stevedore --version` prints. Depends is
# computed from the binaries by dpkg-shlibdeps (package dpkg-dev, in deploy/setup.sh).
# Prints the path of the package on its last line.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build_dir=${BUILD_DIR:-$here/build}
if [ ! -f "$build_dir/CMakeCache.txt" ]; then
  launcher=()
  command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
  cmake -S "$here" -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=Release "${launcher[@]}" >/dev/null
fi
# Only what the package holds: the programs and the Python stubs.
cmake --build "$build_dir" --target stevedore stevedore-segmenters stevedored stevedore_proto_python
(cd "$build_dir" && cpack -G DEB >/dev/null)
version=$(sed -n 's/^CMAKE_PROJECT_VERSION:STATIC=//p' "$build_dir/CMakeCache.txt")
deb="$build_dir/stevedore_${version}_$(dpkg --print-architecture).deb"
[ -f "$deb" ] || { echo "make-deb: cpack did not write $deb" >&2; exit 1; }
echo "$deb"
