#!/usr/bin/env bash
# Installs the Debian 12 packages the build and tests need, skipping those present.
# Runs as root or through sudo; does nothing when everything is there.
set -euo pipefail

packages=(
  cmake ninja-build g++ pkg-config make
  libeigen3-dev libgtest-dev libgmock-dev libbenchmark-dev
  liburdfdom-dev libconsole-bridge-dev libcli11-dev nlohmann-json3-dev libtomlplusplus-dev
  libmujoco-dev libqhull-dev liborocos-kdl-dev
  gnuplot-nox
  clang-14 libclang-rt-14-dev
  # SocketCAN: libsocketcan (netlink restart out of bus-off); the vcan tests run in User-Mode
  # Linux (this kernel has no CAN) with can-utils and python3-can as independent bus peers.
  libsocketcan-dev user-mode-linux kmod iproute2 can-utils python3-can
  # Cortex-M4F images (issue 5): the bare-metal cross compiler, newlib, the C++ headers (not the
  # 300 MB libstdc++ multilibs: the images link none of it), QEMU.
  gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-dev qemu-system-arm
  # The aarch64 companion build: Debian's cross compiler; its tests run under qemu-aarch64.
  g++-aarch64-linux-gnu qemu-user
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0

echo "install-deps: installing ${missing[*]}"
sudo=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "install-deps: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
  sudo="sudo"
fi
export DEBIAN_FRONTEND=noninteractive
if ! $sudo apt-get install -y --no-install-recommends "${missing[@]}"; then
  $sudo apt-get update
  $sudo apt-get install -y --no-install-recommends "${missing[@]}"
fi
