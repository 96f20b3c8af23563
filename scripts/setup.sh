#!/usr/bin/env bash
# Installs what the project needs to build, run and test, from Debian packages only.
# Idempotent: packages already present are skipped, and apt is not touched at all when
# nothing is missing. The Docker image runs this same script, so CI tests what it ships.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev libcpp-httplib-dev nlohmann-json3-dev libsqlite3-dev libhdf5-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  clang-format clang-tidy curl
)

missing=()
for package in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q 'install ok installed' ||
    missing+=("$package")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} packages present"
  exit 0
fi

echo "setup: installing ${missing[*]}"
sudo_cmd=()
[ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
