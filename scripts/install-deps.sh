#!/usr/bin/env bash
# Installs, from Debian's packages, whatever apes needs that is not there yet.
# Idempotent: a second run installs nothing and says so.
set -euo pipefail
packages=(build-essential cmake g++ pkg-config libeigen3-dev libbullet-dev catch2 libcli11-dev
          nlohmann-json3-dev libbenchmark-dev libopenblas-dev)
# --plots adds what the drawing scripts in tools/ need (Debian's matplotlib; run them with
# /usr/bin/python3, which is Debian's interpreter).
[ "${1:-}" = "--plots" ] && packages+=(python3-matplotlib)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
