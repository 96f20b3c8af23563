#!/usr/bin/env bash
# clang-tidy (the checks of .clang-tidy, every finding an error) over the product's sources in
# core/, api/ and server/, with a build's compile database.
#
#   scripts/tidy.sh BUILD_DIR          the sources the last commit or the work tree changed, and
#                                      every source that includes a changed header (from the
#                                      build's own dependency records): what CI runs
#   scripts/tidy.sh BUILD_DIR --all    every product source (about 5 minutes on 2 cores)
#
# Without a previous commit (a shallow clone) or dependency records, every source is checked.
# The tests' sources are left out for now (README: their findings are not fixed yet).
set -euo pipefail
cd "$(dirname "$0")/.."

build=${1:?usage: scripts/tidy.sh BUILD_DIR [--all]}
all=${2:-}
root=$(pwd)

product_sources() {
  git ls-files 'core/*.cpp' 'api/*.cpp' 'server/*.cpp'
}

changed_files() {
  {
    git diff --name-only HEAD^ HEAD 2>/dev/null || echo "--all"
    git diff --name-only HEAD
  } | sort -u
}

# The sources whose object depends on any of the given files, from ninja's records: the first
# line under an object is its source, the lines after it what it included.
dependents() {
  ninja -C "$build" -t deps 2>/dev/null | awk -v root="$root/" -v wanted="$1" '
    BEGIN { n = split(wanted, list, " "); for (i = 1; i <= n; ++i) want[root list[i]] = 1 }
    /^[^ ]/ { source = ""; next }
    /^    / { path = $1
              if (source == "") source = path
              if (path in want) print substr(source, length(root) + 1) }' | sort -u
}

if [[ "$all" == "--all" ]]; then
  selected=$(product_sources)
else
  changed=$(changed_files)
  if grep -qx -- "--all" <<<"$changed" || [[ -z "$(ninja -C "$build" -t deps 2>/dev/null | head -1)" ]]; then
    selected=$(product_sources)
  else
    selected=$(comm -12 <(product_sources | sort) \
      <({ grep -E '\.cpp$' <<<"$changed" || true; dependents "$(tr '\n' ' ' <<<"$changed")"; } | sort -u))
  fi
fi

if [[ -z "$selected" ]]; then
  echo "clang-tidy: no product source changed"
  exit 0
fi
count=$(wc -l <<<"$selected")
echo "clang-tidy: $count source(s)"
# GCC-only warning options in the compile database are not clang's to know.
filter=$(sed 's/[.]/[.]/g; s|^|^'"$root"'/|; s/$/$/' <<<"$selected" | paste -sd '|')
run-clang-tidy -p "$build" -j "$(nproc)" -quiet -extra-arg=-Wno-unknown-warning-option \
  "$filter" >"$build/clang-tidy.log" 2>&1 || {
  grep -E 'error:|warning:' "$build/clang-tidy.log" | sort -u
  echo "clang-tidy: findings above (whole output in $build/clang-tidy.log)"
  exit 1
}
echo "clang-tidy: clean"
