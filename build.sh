#!/usr/bin/env bash
# Installs what is missing (Debian 12 packages), configures and builds qcar.
# Idempotent: a second run installs nothing and rebuilds only what changed.
#   ./build.sh            release build in ./build
#   QCAR_PRESET=dev ./build.sh
set -euo pipefail
cd "$(dirname "$0")"

PACKAGES=(
  build-essential cmake pkg-config git
  libeigen3-dev libsundials-dev libfastrtps-dev libfastcdr-dev fastddsgen
  libgtest-dev libgmock-dev libbenchmark-dev
  libtoml11-dev nlohmann-json3-dev libcli11-dev libfmt-dev
  libceres-dev libzstd-dev
  libssl-dev openssl
  iproute2 iptables fastdds-tools
  python3 util-linux
  clang ccache
  slurmctld slurmd slurm-client munge
  libboost1.81-dev
)
# Node.js + npm run the MCAP interoperability test (@mcap/core); Chromium
# renders the diagnosis report in its test. Installed from Debian only when
# the commands are missing: a machine with another Node.js build keeps it
# (Debian's npm package conflicts with non-Debian nodejs packages).
command -v node >/dev/null 2>&1 && command -v npm >/dev/null 2>&1 || PACKAGES+=(nodejs npm)
command -v chromium >/dev/null 2>&1 || PACKAGES+=(chromium)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "build.sh: installing ${missing[*]}" >&2
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO=sudo
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

preset="${QCAR_PRESET:-release}"
cmake --preset "$preset" >/dev/null
cmake --build --preset "$preset" -j "$(nproc)"
