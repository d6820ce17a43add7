#!/usr/bin/env bash
# Installs every Debian package PAW4D needs to build, test and run, idempotently and
# non-interactively. Only Debian's package archive is used; nothing else is downloaded.
#
#   scripts/install-deps.sh          # install what is missing (needs root or sudo)
#   scripts/install-deps.sh --check  # list what is missing, install nothing (exit 1 if any)
set -euo pipefail

packages=(
  # toolchain
  build-essential cmake pkg-config git ccache
  # core
  libeigen3-dev libopencv-dev libopenexr-dev libassimp-dev libfmt-dev nlohmann-json3-dev
  libcli11-dev libtbb-dev zlib1g-dev libzip-dev libssl-dev
  # implicit modelling, mesh checks, voxel export: OpenVDB level sets and .vdb files, CGAL
  libopenvdb-dev libcgal-dev libgmp-dev libmpfr-dev libboost-dev
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev
  # fuzzing (make fuzz): clang with libFuzzer and the sanitizer runtimes
  clang-14 libfuzzer-14-dev libclang-rt-14-dev
  # dataset generation
  blender
  # leaderboard checks: the HTML page in headless Chromium, the LaTeX table compiled
  chromium texlive-latex-base texlive-latex-recommended
  # independent cross-checks (run with /usr/bin/python3)
  python3-numpy python3-scipy python3-open3d python3-skimage
  # test fixtures in other tools' own formats (PFERD videos written with OpenCV)
  python3-opencv
  # the paw4d Python package (python/) and its tests; torch only for the optional paw4d.torch
  pybind11-dev python3-pybind11 python3-dev python3-pytest python3-torch
  # plots of docs/results.md (scripts/plot_prior_levels.py)
  python3-matplotlib
  # the readers a Python user tries on dataset depth EXRs (tests read real depth files with them)
  python3-opencv python3-imageio libfreeimage3
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ "${1:-}" = "--check" ]; then
  if [ ${#missing[@]} -eq 0 ]; then echo "install-deps: all ${#packages[@]} packages present"; exit 0; fi
  echo "install-deps: missing: ${missing[*]}"; exit 1
fi

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present" >&2
  exit 0
fi

sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "install-deps: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
  sudo_cmd=(sudo)
fi

echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "install-deps: done" >&2
