#!/usr/bin/env bash
# Every reliability suite against one granular-server binary, full size by default; --short
# runs the versions that CI runs (tests/CMakeLists.txt registers them as reliability.*).
#   tests/reliability/run.sh [--short] [path/to/granular-server]
# The disk-full suite needs root (it mounts a small tmpfs) and is skipped otherwise.
set -uo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)

short=false
if [ "${1:-}" = --short ]; then
  short=true
  shift
fi
server=${1:-$here/../../build/release/server/granular-server}
[ -x "$server" ] || {
  echo "no granular-server at $server (build it: cmake --preset release && cmake --build --preset release)" >&2
  exit 2
}
python=/usr/bin/python3
[ -x "$python" ] || python=python3

if $short; then
  suites=("bad_input.py --count 3000" "crash.py --kills 8 --checkpoint-kills 3" "disk_full.py"
    "load.py --seconds 5 --wrk-seconds 2" "determinism.py" "access.py"
    "operations.py --kills 12")
else
  suites=("bad_input.py --count 20000" "crash.py --kills 30 --checkpoint-kills 12" "disk_full.py"
    "load.py --seconds 20 --wrk-seconds 10" "determinism.py" "access.py"
    "operations.py --kills 50")
fi

failed=()
for suite in "${suites[@]}"; do
  read -r script arguments <<<"$suite"
  echo "=== $script $arguments"
  start=$SECONDS
  # shellcheck disable=SC2086 # the arguments are words on purpose
  "$python" "$here/$script" --server "$server" $arguments
  code=$?
  case $code in
    0) echo "=== $script: passed in $((SECONDS - start)) s" ;;
    77) echo "=== $script: skipped" ;;
    *)
      echo "=== $script: FAILED (exit $code)"
      failed+=("$script")
      ;;
  esac
done
if [ ${#failed[@]} -gt 0 ]; then
  echo "failed: ${failed[*]}"
  exit 1
fi
echo "all reliability suites passed"
