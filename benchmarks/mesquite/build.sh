#!/usr/bin/env bash
# Build Mesquite (LGPL, trilinos/mesquite) standalone and the mq_driver
# benchmark program, outside the hepsmooth package.
#
#   build.sh SRC_DIR BUILD_DIR
#
# SRC_DIR   an exported Mesquite source tree (top-level CMakeLists.txt,
#           configure.ac, src/ ...).  Nothing is downloaded.
# BUILD_DIR where Mesquite is configured/built and mq_driver is placed.
#
# Idempotent: if BUILD_DIR already holds libmesquite.a and an mq_driver newer
# than driver.cpp, nothing is rebuilt.  Prints the driver path on the last
# line of stdout.
#
# Environment: JOBS (make -j, default 2), CXX (default g++),
#              CMAKE (default cmake), DRIVER_CXXFLAGS (default -O2).
set -euo pipefail

if [ $# -ne 2 ]; then
  echo "usage: $0 SRC_DIR BUILD_DIR" >&2
  exit 2
fi

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
SRC="$(cd "$1" && pwd)"
mkdir -p "$2"
BUILD="$(cd "$2" && pwd)"
JOBS="${JOBS:-2}"
CXX="${CXX:-g++}"
CMAKE="${CMAKE:-cmake}"
DRIVER_CXXFLAGS="${DRIVER_CXXFLAGS:--O2}"

LIB="$BUILD/src/libmesquite.a"
DRIVER="$BUILD/mq_driver"

if [ ! -f "$SRC/CMakeLists.txt" ] || [ ! -d "$SRC/src/Wrappers" ]; then
  echo "error: $SRC does not look like a Mesquite source tree" >&2
  exit 1
fi
for tool in "$CMAKE" "$CXX" make; do
  if ! command -v "$tool" >/dev/null 2>&1; then
    echo "error: '$tool' not found (e.g. apt-get install cmake g++ make)" >&2
    exit 1
  fi
done

if [ -f "$LIB" ] && [ -x "$DRIVER" ] && [ "$DRIVER" -nt "$HERE/driver.cpp" ] \
   && [ "$DRIVER" -nt "$LIB" ]; then
  echo "already built" >&2
  echo "$DRIVER"
  exit 0
fi

# 1. Configure Mesquite (standalone CMake, TriBITS stubs, cbrt forced on:
#    its CHECK_FUNCTION_EXISTS(cbrt) links without -lm, fails, and Mesquite
#    then falls back to pow(x, 1/3), which is NaN for x < 0).
if [ ! -f "$BUILD/CMakeCache.txt" ]; then
  "$CMAKE" -S "$SRC" -B "$BUILD" \
    -DCMAKE_PROJECT_INCLUDE="$HERE/stubs.cmake" \
    -DHAVE_CBRT=1 \
    -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_CXX_COMPILER="$(command -v "$CXX")" >&2
fi

# 2. Build the library only (the utils/ programs are not needed).
if [ ! -f "$LIB" ]; then
  make -C "$BUILD" -j"$JOBS" mesquite >&2
fi

# 3. Build the driver against the build tree (Mesquite has no install rules
#    in its standalone CMake, so headers come from the source tree plus the
#    generated config headers in the build tree).
INCS=(-I"$BUILD/src/include" -I"$BUILD")
while IFS= read -r d; do
  INCS+=(-I"$d")
done < <(find "$SRC/src" -type f \( -name '*.hpp' -o -name '*.h' \) -printf '%h\n' | sort -u)

"$CXX" $DRIVER_CXXFLAGS -DNDEBUG -DMESQUITE_STATIC_LIB -Wno-deprecated-declarations \
  "${INCS[@]}" "$HERE/driver.cpp" "$LIB" -lm -o "$DRIVER.tmp" >&2
mv -f "$DRIVER.tmp" "$DRIVER"

echo "built $DRIVER" >&2
echo "$DRIVER"
