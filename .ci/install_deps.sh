#!/usr/bin/env bash
# Installs every Debian 12 package grainflow needs (the one list, in one place). Run as root.
set -euo pipefail
packages=(
  # toolchain
  g++ cmake make git pkg-config python3
  # engine
  libopenmpi-dev openmpi-bin libeigen3-dev libhdf5-openmpi-dev libtoml11-dev libcli11-dev
  # tests
  libgtest-dev googletest
  # figures (docs/figures/make_figures.py, speedup.py and their tests)
  python3-matplotlib python3-numpy python3-h5py python3-scipy
  # in situ: ParaView 5.11 (legacy Catalyst) and the -dev packages its CMake config needs
  paraview paraview-dev python3-paraview libboost-dev
  libutfcpp-dev liblz4-dev libdouble-conversion-dev libfreetype-dev libx11-dev libglew-dev
  libexpat1-dev zlib1g-dev libpng-dev libjpeg-dev libtiff-dev libxml2-dev libgl2ps-dev
  libpugixml-dev libjsoncpp-dev libogg-dev libtheora-dev libnetcdf-dev libxt-dev libgl-dev
  # off-screen rendering with an X-only ParaView, and movies of image series
  xvfb xauth ffmpeg
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
