#!/usr/bin/env bash
# Installs the Debian 12 packages fusemap builds and tests with. Idempotent: packages already
# present are left alone, and apt is only asked when something is missing.
#
#   scripts/install-deps.sh            core set (build + tests + ROS 1 / ROS 2 bag input + plots + headless
#                                      chromium for the HTML report test)
#   FUSEMAP_WITH_PCL=1 scripts/...     also PCL (optional baseline / reference PCD reader, ~1.3 GB)
#
# libopenblas0-serial becomes the system's libblas.so.3 (Debian's alternatives rank it above
# ATLAS): CHOLMOD's supernodal factorization then runs on its AVX2/AVX-512 kernels, about 1.4x
# faster on sphere2500 than on Debian's generic ATLAS build. Serial: fusemap threads itself.
set -euo pipefail

packages=(
  build-essential cmake pkg-config git
  libeigen3-dev libceres-dev libsuitesparse-dev libgoogle-glog-dev libgflags-dev
  libblas-dev libopenblas0-serial
  libnanoflann-dev libtbb-dev
  libyaml-cpp-dev libcli11-dev libspdlog-dev libfmt-dev nlohmann-json3-dev
  libgeographiclib-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  librosbag-storage-dev libsensor-msgs-dev libnav-msgs-dev libgeometry-msgs-dev
  libsqlite3-dev
  python3-matplotlib python3-numpy
  chromium
  clang libclang-rt-14-dev  # make fuzz: clang with its libFuzzer and ASan/UBSan runtimes
  clang-format              # make format / format-check (.clang-format)
  clang-tidy                # make tidy (.clang-tidy)
)
if [[ "${FUSEMAP_WITH_PCL:-0}" == "1" ]]; then
  packages+=(libpcl-dev)
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [[ ${#missing[@]} -eq 0 ]]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
