#!/usr/bin/env bash
# Installs every Debian package gpmpc needs to build, test, plot and watch
# itself, to authenticate its messages (libsodium), to read arm files
# (urdfdom), to check its dynamics against KDL (orocos-kdl, kdl-parser), to
# simulate arms with an independent physics engine (ODE), to fuzz itself (clang-14
# with libFuzzer) and to check its layout (clang-format-14), to measure its
# loop against the machine (rt-tests: cyclictest) and to run sweeps on every
# core (GNU parallel).
# Idempotent: packages already present are left as they are.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git ca-certificates
  libeigen3-dev
  liblcm-dev liblcm-bin liblcm-java libglib2.0-dev
  libspdlog-dev libfmt-dev
  catch2 libbenchmark-dev
  libtomlplusplus-dev libcli11-dev
  libmatio-dev zlib1g-dev nlohmann-json3-dev
  libsodium-dev
  liburdfdom-dev liborocos-kdl-dev libkdl-parser-dev libode-dev libxxhash-dev
  default-jdk-headless default-jre libjchart2d-java
  python3 python3-numpy python3-matplotlib
  iproute2 util-linux
  parallel
  rt-tests
  clang-14 libclang-rt-14-dev clang-format-14
)

if [ "$(id -u)" -eq 0 ]; then
  sudo=()
else
  sudo=(sudo)
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
"${sudo[@]}" apt-get update -q
"${sudo[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
