#!/usr/bin/env bash
# The Python examples (examples/run_service.py, examples/read_run.py, and
# examples/preparation_study.py on two tiny points) against the real
# granular-server, as a researcher would use them: launch a small run with a bearer token,
# download it, redraw Figs. 2 and 4 from its snapshots and check them against the served
# texture; then that the check fails on tampered numbers (in the JSON and in the snapshots),
# and that the launcher fails, with the server's reason, on a refused POST and a cancelled run.
#   usage: python_examples.sh path/to/granular-server path/to/python3 path/to/examples
# Exit 77 (skipped) when the Python has not h5py, matplotlib, numpy and requests.
set -euo pipefail

server_bin=${1:?usage: python_examples.sh SERVER PYTHON EXAMPLES_DIR}
python=${2:?usage: python_examples.sh SERVER PYTHON EXAMPLES_DIR}
examples=${3:?usage: python_examples.sh SERVER PYTHON EXAMPLES_DIR}

if ! missing=$("$python" -c '
import importlib.util, sys
names = ["h5py", "matplotlib", "numpy", "requests"]
absent = [n for n in names if importlib.util.find_spec(n) is None]
print(" ".join(absent)); sys.exit(1 if absent else 0)'); then
  echo "SKIP: $python lacks the Python modules: $missing" \
    "(Debian: apt-get install python3-h5py python3-matplotlib python3-numpy python3-requests)"
  exit 77
fi

# shellcheck source=tests/lib/server_harness.sh
source "$(dirname "$0")/../lib/server_harness.sh"
harness_init examples
trap harness_cleanup EXIT

step "start the server on a free port, with a token"
token="examples-secret"
# The token through the environment, as the server's --help advises.
GRANULAR_TOKEN=$token start_server "$work/data" --workers 1

step "run_service.py: a small run (tests/integration/server.sh's tiny one), file + option"
# Under a second of simulation: 150 grains, 10 D wide, 0.02 degree and 0.02 per step.
echo '{"grains": 150, "width": 10, "time_step": 0.02}' >"$work/params.json"
GRANULAR_TOKEN=$token "$python" "$examples/run_service.py" "$work/params.json" \
  --tilt-rate 0.02 --server "$url" --out "$work/run" --poll 0.2 >"$work/launch.out" ||
  fail "run_service.py failed"
[ "$(cat "$work/launch.out")" = "$work/run" ] || fail "stdout is not the output directory"
for file in run.json texture.json data.h5; do
  [ -s "$work/run/$file" ] || fail "run_service.py did not save $file"
done
grep -q '"status": "succeeded"' "$work/run/run.json" || fail "run.json is not the succeeded run"

step "read_run.py: Figs. 2 and 4 from the snapshots, checked against texture.json"
"$python" "$examples/read_run.py" "$work/run/data.h5" --texture "$work/run/texture.json" \
  --figure "$work/fig.png" | tee "$work/check.out" || fail "read_run.py found a difference"
grep -q '^OK: largest difference' "$work/check.out" || fail "no OK line"
[ "$(head -c 8 "$work/fig.png" | od -An -tx1 | tr -d ' \n')" = 89504e470d0a1a0a ] ||
  fail "the figure is not a PNG"
[ "$(stat -c %s "$work/fig.png")" -gt 20000 ] || fail "the figure is nearly empty"

step "read_run.py against the file's own /texture group"
"$python" "$examples/read_run.py" "$work/run/data.h5" --figure "$work/fig-h5.png" ||
  fail "read_run.py disagrees with the file's /texture"

step "the check fails on tampered numbers"
# expect_mismatch WHAT read_run.py-args...: it must exit 1 (a difference), not 0 or 2.
expect_mismatch() {
  local what=$1 code=0
  shift
  "$python" "$examples/read_run.py" "$@" --figure "$work/fig-tampered.png" \
    >"$work/tampered.out" 2>&1 || code=$?
  [ "$code" = 1 ] || fail "$what: read_run.py exited $code, expected 1: $(cat "$work/tampered.out")"
  grep -q '^MISMATCH' "$work/tampered.out" || fail "$what: no MISMATCH line"
  echo "   $what: $(grep '^MISMATCH' "$work/tampered.out")"
}
# One value of p_xi (Fig. 2) and one of a_xi (Fig. 4) moved by 1e-6, above the 1e-9 tolerance.
"$python" - "$work/run/texture.json" "$work" <<'EOF'
import json, sys
doc = json.load(open(sys.argv[1]))
doc["p_xi"][0] += 1e-6
json.dump(doc, open(sys.argv[2] + "/tampered-pxi.json", "w"))
doc = json.load(open(sys.argv[1]))
doc["fabric"]["anisotropy"][50] += 1e-6
json.dump(doc, open(sys.argv[2] + "/tampered-fabric.json", "w"))
EOF
expect_mismatch "p_xi[0] + 1e-6 in the JSON" "$work/run/data.h5" \
  --texture "$work/tampered-pxi.json"
expect_mismatch "anisotropy[50] + 1e-6 in the JSON" "$work/run/data.h5" \
  --texture "$work/tampered-fabric.json"
# One contact of the window's first snapshot brought onto the Coulomb cone (f_T = mu f_N):
# the recomputation must see it, so read_run.py really reads the snapshots.
cp "$work/run/data.h5" "$work/tampered.h5"
"$python" - "$work/tampered.h5" <<'EOF'
import h5py, numpy as np, sys
with h5py.File(sys.argv[1], "r+") as f:
    low = f["texture"].attrs["window_low"]
    name = next(n for n in sorted(f["snapshots"]) if f["snapshots"][n].attrs["theta"] >= low - 1e-9)
    force = f["snapshots"][name]["contact_force"]
    values = force[()]
    eta = np.abs(values[:, 1]) / (f.attrs["friction"] * values[:, 0])
    c = int(np.argmin(np.where(values[:, 0] > 0, eta, np.inf)))
    values[c, 1] = f.attrs["friction"] * values[c, 0]
    force[...] = values
EOF
expect_mismatch "one contact of the snapshots at eta = 1" "$work/tampered.h5" \
  --texture "$work/run/texture.json"

step "run_service.py fails with the server's reason: no token (401)"
code=0
env -u GRANULAR_TOKEN "$python" "$examples/run_service.py" --grains 150 --width 10 \
  --server "$url" --out "$work/never" 2>"$work/refused.err" || code=$?
[ "$code" = 1 ] || fail "a refused POST exited $code, expected 1"
grep -q 'HTTP 401' "$work/refused.err" || fail "the 401 is not reported: $(cat "$work/refused.err")"
[ ! -e "$work/never" ] || fail "a refused run left an output directory"
sed 's/^/   /' "$work/refused.err"

step "run_service.py fails when its run is cancelled"
# A run of 2e6 steps (tests/integration/server.sh's slow one), cancelled from outside.
code=0
GRANULAR_TOKEN=$token "$python" "$examples/run_service.py" --grains 20 --width 4 \
  --tilt-rate 0.000005 --theta-max 10 --set series_every=1000 --server "$url" \
  --out "$work/cancelled" --poll 0.2 2>"$work/cancel.err" &
launcher=$!
id=""
for _ in $(seq 1 100); do
  id=$(sed -n 's/^run \([0-9a-f]*\) .*/\1/p' "$work/cancel.err" | head -1)
  [ -n "$id" ] && break
  sleep 0.1
done
[ -n "$id" ] || fail "run_service.py did not say its run id: $(cat "$work/cancel.err")"
sleep 1
curl -sS --max-time 30 -o /dev/null -X POST -H "Authorization: Bearer $token" \
  "$url/runs/$id/cancel"
wait "$launcher" || code=$?
[ "$code" = 1 ] || fail "a cancelled run exited $code, expected 1: $(cat "$work/cancel.err")"
grep -q "run $id cancelled" "$work/cancel.err" || fail "no 'cancelled': $(cat "$work/cancel.err")"
tail -1 "$work/cancel.err" | sed 's/^/   /'

step "preparation_study.py: two tiny points, two seeds each, made and tabulated"
granular_bin="$(dirname "$server_bin")/granular"
printf '%s\n' 'ld {"preparation": "lattice_drop"}' 'dep {"preparation": "deposit"}' \
  >"$work/points.txt"
tiny='{"grains": 60, "width": 8, "tilt_rate": 0.05, "time_step": 0.02, "theta_max": 60}'
study=("$python" "$examples/preparation_study.py")
"${study[@]}" run "$work/points.txt" --dir "$work/study" --seeds 1 2 --jobs 2 \
  --granular "$granular_bin" --base "$tiny" >"$work/study.out" || fail "the study's runs failed"
[ "$(grep -c ': made$' "$work/study.out")" = 4 ] || fail "not 4 runs made: $(cat "$work/study.out")"
"${study[@]}" run "$work/points.txt" --dir "$work/study" --seeds 1 2 --granular "$granular_bin" \
  --base "$tiny" >"$work/again.out" || fail "the study's second pass failed"
[ "$(grep -c ': kept$' "$work/again.out")" = 4 ] || fail "a second pass made runs again"
"${study[@]}" table "$work/points.txt" --dir "$work/study" --seeds 1 2 >"$work/table.md" ||
  fail "the study's table failed"
grep -q '^| dep | `{"preparation": "deposit"}` | 2 | ' "$work/table.md" ||
  fail "no bed row of the deposit: $(cat "$work/table.md")"
grep -Eq '^\| dep \|.*\| [0-9]+ / 13 \| [0-9]+ / 13 \| [0-9]+ \|$' "$work/table.md" ||
  fail "no scored row of the deposit: $(cat "$work/table.md")"
sed 's/^/   /' "$work/table.md" | cut -c1-120

step "stop the server"
kill -TERM "$pid"
code=0
wait "$pid" || code=$?
pid=""
[ "$code" = 0 ] || fail "the server exited $code on SIGTERM"
echo "examples.python: all passed"
