#!/usr/bin/env bash
# clang-tidy (the checks of .clang-tidy, every finding an error) over every translation unit of
# a build: the engine, the API, the server, the tests and the benchmarks.
#
#   scripts/tidy.sh BUILD_DIR [REGEX]   REGEX: only the compile database's entries that match
#
# The build's compile database is enough (nothing is compiled). Most targets build as unity
# translation units (CMakeLists.txt): clang-tidy then checks each batch of files once, which
# parses the heavy headers once per batch rather than once per file, and reports each file's
# findings under the file's own name (the header filter covers the sources).
set -euo pipefail
cd "$(dirname "$0")/.."

build=${1:?usage: scripts/tidy.sh BUILD_DIR [REGEX]}
select=${2:-.}
database="$build/compile_commands.json"
[[ -f "$database" ]] || { echo "clang-tidy: no $database (configure the build first)"; exit 1; }

logs="$build/clang-tidy"
rm -rf "$logs"
mkdir -p "$logs"
entries=$(python3 -c 'import json, sys
for entry in json.load(open(sys.argv[1])): print(entry["file"])' "$database" | grep -E -- "$select" || true)
[[ -n "$entries" ]] || { echo "clang-tidy: no entry matches $select"; exit 1; }
echo "clang-tidy: $(wc -l <<<"$entries") translation unit(s)"

# The configuration is named explicitly because the unity sources live in the build directory,
# outside the tree whose .clang-tidy clang-tidy would look for. A unity source is a list of
# #include "x.cpp", which is what bugprone-suspicious-include exists to flag. GCC-only warning
# options in the compile database are not clang's to know.
export build logs
xargs -P "$(nproc)" -I{} bash -c '
  log="$logs/$(md5sum <<<"$1" | cut -c1-12).log"
  clang-tidy -p "$build" --config-file=.clang-tidy --checks=-bugprone-suspicious-include \
    --quiet --extra-arg=-Wno-unknown-warning-option "$1" >"$log" 2>&1 || echo "$1" >>"$log.failed"
' _ {} <<<"$entries"

if compgen -G "$logs/*.failed" >/dev/null; then
  cat "$logs"/*.log | grep -E '(error|warning):' | sort -u
  echo "clang-tidy: findings above (each unit's whole output in $logs/)"
  exit 1
fi
echo "clang-tidy: clean"
