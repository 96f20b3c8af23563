#!/usr/bin/env bash
# The flags of `granular run` and `granular bed` (server/src/cli/granular_main.cpp, kCliFlags):
# each flag's bad value or missing value is refused with exit code 2 and a message naming it,
# the flags of `run` alone are unknown to `bed`, and a small run and bed with every flag write
# what the flags ask for.
#   usage: tests/integration/cli_flags.sh path/to/granular-server  (granular is beside it)
set -euo pipefail

granular="$(dirname "${1:?usage: cli_flags.sh path/to/granular-server}")/granular"
[ -x "$granular" ] || { echo "FAIL: no granular beside $1" >&2; exit 1; }
work=$(mktemp -d "${TMPDIR:-/tmp}/granular-cli.XXXXXX")
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

# refused EXPECTED-TEXT ARGS...: exit code 2, EXPECTED-TEXT on stderr, nothing written.
refused() {
  local expected=$1
  shift
  local code=0
  "$granular" "$@" >"$work/out" 2>"$work/err" || code=$?
  [ "$code" = 2 ] || fail "granular $*: exit $code, expected 2"
  grep -qF -- "$expected" "$work/err" || fail "granular $*: no '$expected' in: $(head -2 "$work/err")"
  [ ! -e "$work/never.h5" ] || fail "granular $*: wrote its --out"
}

out=(--out "$work/never.h5")
refused "--threads needs an integer from 1 to 64" run "${out[@]}" --threads 0
refused "--threads needs an integer from 1 to 64" run "${out[@]}" --threads 65
refused "--threads needs an integer from 1 to 64" run "${out[@]}" --threads two
refused "--threads needs an integer from 1 to 64" run "${out[@]}" --threads
refused "--checkpoint-every must be a number of seconds in [0.1, 86400]" run "${out[@]}" \
  --checkpoint-every 0
refused "--checkpoint-every must be a number of seconds in [0.1, 86400]" run "${out[@]}" \
  --checkpoint-every 1s
for flag in --out --texture --bed --result --progress --bed-cache; do
  refused "$flag needs a" run "$flag"
done
refused "--checkpoint-every needs a number of seconds" run --checkpoint-every
refused "--out is required" run
for flag in --texture --bed --result --progress --resume --checkpoint-every; do
  refused "unknown argument '$flag'" bed "${out[@]}" "$flag"
done
refused "unknown argument '--colour'" run "${out[@]}" --colour
refused "unknown command 'walk'" walk
echo "refusals: every flag of the table named"

params='{"grains":60,"width":8,"tilt_rate":0.05,"time_step":0.02,"theta_max":40}'
echo "$params" >"$work/params.json"
"$granular" bed "$work/params.json" --out "$work/bed.json" --threads 1 --bed-cache "$work/beds" \
  >"$work/bed-summary.json" 2>"$work/bed.err" || fail "granular bed: $(tail -2 "$work/bed.err")"
jq -e '.grain_velocity | length > 0' "$work/bed.json" >/dev/null ||
  fail "granular bed exported no velocities"
[ -n "$(ls "$work/beds")" ] || fail "granular bed left its --bed-cache empty"
"$granular" run "$work/params.json" --out "$work/run.h5" --texture "$work/texture.json" \
  --result "$work/result.json" --progress "$work/progress.json" --threads 1 --no-bed-cache \
  --resume --checkpoint-every 0.5 2>"$work/run.err" || fail "granular run: $(tail -2 "$work/run.err")"
for file in run.h5 texture.json result.json progress.json; do
  [ -s "$work/$file" ] || fail "granular run wrote no $file"
done
jq -e '.theta_c > 0' "$work/texture.json" >/dev/null || fail "the texture has no theta_c"
[ ! -e "$work/run.checkpoint.h5" ] && [ ! -e "$work/run.checkpoint.snapshots" ] ||
  fail "--resume left its checkpoint after the run ended"
echo "a bed and a run with every flag wrote what the flags ask for"
