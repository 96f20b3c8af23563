#!/usr/bin/env bash
# Installs what the project needs to build, run and test, from Debian packages only.
# Idempotent: packages already present are skipped, and apt is not touched at all when
# nothing is missing. The Docker image runs this same script (its build stage without
# arguments, its runtime stage with --runtime), so CI tests what it ships.
#   scripts/setup.sh            everything: build, run, test
#   scripts/setup.sh --build    what building needs (the image's build stage)
#   scripts/setup.sh --runtime  only what the built server needs to run
set -euo pipefail

runtime_packages=(
  libcpp-httplib0.11 libhdf5-103-1 libsqlite3-0 libprometheus-cpp-core1.0 libbrotli1 zlib1g curl ca-certificates
)

build_packages=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev libcpp-httplib-dev nlohmann-json3-dev libsqlite3-dev libhdf5-dev
  prometheus-cpp-dev libbrotli-dev zlib1g-dev
)

test_packages=(
  libgtest-dev libgmock-dev libbenchmark-dev
  clang-format clang-tidy curl
  # The server's integration test (tests/integration): jq reads the API's JSON, h5ls checks
  # the layout of a downloaded run file.
  jq hdf5-tools
  # ... and Debian's python3 checks the API's answers and examples against api/openapi.yaml.
  python3-yaml python3-jsonschema
  # The reliability suites (tests/reliability): wrk loads the read endpoints, strace kills the
  # server in the middle of a given write, mount puts the data on a small tmpfs.
  wrk strace mount
  # The web page's browser test (tests/e2e): Node (its npm installs playwright-core) and
  # Chromium. Not Debian's npm package: it conflicts with a NodeSource nodejs, which has npm.
  nodejs chromium
  # The Slurm harness (tests/slurm): a real one-node cluster that the tests start themselves.
  # Debian's split packages rather than the slurm-wlm metapackage, which only pulls in these
  # three; munge authenticates the clients to the daemons.
  slurmctld slurmd slurm-client munge
  # The Python examples (examples/, docs/python.md) and the XDMF check of the integration
  # test: h5py reads the run files, matplotlib draws headless, requests drives the service.
  python3-h5py python3-matplotlib python3-numpy python3-requests python3-pandas
  # The image's test (scripts/container-test.sh): podman builds and runs docker/Dockerfile,
  # debootstrap makes its bookworm base where no image registry is reachable. runc named,
  # so that podman's "crun | runc" dependency is not met by crun alone: crun starts no
  # container on a host with cgroups in hybrid mode (the project's machine), runc does.
  podman runc debootstrap
  # The operations suite (tests/reliability/operations.py): a real Prometheus scrapes
  # /metrics; podman-compose brings docker/compose.yaml up.
  prometheus podman-compose
)

case "${1:-}" in
  "") packages=("${build_packages[@]}" "${test_packages[@]}") ;;
  --build) packages=("${build_packages[@]}") ;;
  --runtime) packages=("${runtime_packages[@]}") ;;
  *)
    echo "usage: scripts/setup.sh [--runtime]" >&2
    exit 2
    ;;
esac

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
