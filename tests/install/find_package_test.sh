#!/usr/bin/env bash
# Installs the built toolkit into a temporary prefix and builds a separate CMake project against
# it through find_package(paw4d): a program that links paw4d::core and runs, and one translation
# unit that includes every installed header, linked with every exported library. Fails when a
# library's folder has no installed header (the install rule must follow the folders, e.g.
# dataset_gen/ for paw4d::gen) or when an installed header does not compile on its own include
# path. Usage: find_package_test.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$1
source=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cmake --install "$build" --prefix "$work/prefix" >/dev/null
include="$work/prefix/include/paw4d"

# One header of every library: each folder of a paw4d library is installed.
for folder in core geometry formats model eval dataset_gen baselines_io reconstruct leaderboard; do
  if ! compgen -G "$include/$folder/*.h" >/dev/null; then
    echo "find_package_test: no header of $folder/ installed under $include" >&2
    exit 1
  fi
done
if compgen -G "$include/*/commands.h" >/dev/null; then
  echo "find_package_test: a command header (commands.h) was installed; commands belong to the executables" >&2
  exit 1
fi

# Every installed header, in one translation unit.
all_headers="$work/all_headers.cc"
(cd "$include" && find . -name '*.h' | sed 's|^\./||' | LC_ALL=C sort | sed 's|.*|#include "&"|') >"$all_headers"
echo "int main() { return 0; }" >>"$all_headers"
echo "find_package_test: $(grep -c '^#include' "$all_headers") installed headers in one translation unit"

cmake -S "$source/tests/install/consumer" -B "$work/consumer" -DCMAKE_PREFIX_PATH="$work/prefix" \
      -DCMAKE_BUILD_TYPE=Release -DPAW4D_ALL_HEADERS="$all_headers" >/dev/null
cmake --build "$work/consumer" -j2 >/dev/null
"$work/consumer/consumer"
"$work/consumer/all_headers"
