#!/usr/bin/python3
"""The server's read endpoints under load: a bench script that prints figures (not a test).

  tests/bench/read_bench.py --server PATH/granular-server [--runs 16] [--seconds 5]

Starts the server on a free port with a fresh data folder, runs `runs` tiny tilt experiments
to the end, then measures with wrk (Debian's package; -c connections, kept alive):
  1. GET /runs?limit=20 alone (-t2 -c32);
  2. GET /runs/<id>/series over every run in turn, alone (-t2 -c32);
  3. both at once, each with -t1 -c16: what the list answers while series are read;
  4. GET /runs/<id>/network over every run in turn (-t2 -c32).
Prints requests per second and the p50 and p99 latencies of each. The machine's 2 cores are
shared by wrk and the server: compare figures measured in one run of this script."""
import argparse
import os
import re
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "reliability"))
import harness  # noqa: E402

ROTATE = """
local paths = {}
init = function(args) for _, path in ipairs(args) do paths[#paths + 1] = path end end
local next_path = 0
request = function()
  next_path = next_path % #paths + 1
  return wrk.format("GET", paths[next_path])
end
"""


def start_wrk(base, paths, seconds, threads, connections, script):
    command = ["wrk", "-t%d" % threads, "-c%d" % connections, "-d%ds" % seconds, "--latency",
               "-s", script, base + paths[0], "--"] + paths
    return subprocess.Popen(command, stdout=subprocess.PIPE, text=True)


def figures(process):
    output = process.communicate()[0]
    rps = float(re.search(r"Requests/sec:\s+([\d.]+)", output).group(1))

    def latency(label):
        match = re.search(r"^\s+%s\s+([\d.]+)(us|ms|s)\s*$" % label, output, re.M)
        return float(match.group(1)) * {"us": 1e-3, "ms": 1.0, "s": 1e3}[match.group(2)]

    bad = re.search(r"Non-2xx or 3xx responses: (\d+)", output)
    harness.check(not bad, "non-2xx answers: %s" % (bad and bad.group(1)))
    return "%8.0f req/s  p50 %7.2f ms  p99 %7.2f ms" % (rps, latency("50%"), latency("99%"))


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--server", required=True)
    parser.add_argument("--runs", type=int, default=16)
    parser.add_argument("--seconds", type=int, default=5)
    args = parser.parse_args()

    work = harness.work_dir("read-bench")
    server = harness.Server(args.server, work + "/data", harness.web_dir(work),
                            args=["--workers", "2"]).start()
    try:
        client = server.client()
        ids = []
        for i in range(args.runs):
            answer = client.request("POST", "/runs", dict(harness.TINY_RUN, name="read-%d" % i))
            harness.check(answer.status == 202, "POST /runs -> %d" % answer.status)
            ids.append(answer.json()["id"])
        finished = harness.wait_terminal(client, ids, 600)
        harness.check(all(r["status"] == "succeeded" for r in finished.values()),
                      "a run did not succeed")
        client.close()
        script = os.path.join(work, "rotate.lua")
        with open(script, "w") as f:
            f.write(ROTATE)
        series = ["/runs/%s/series" % i for i in ids]
        network = ["/runs/%s/network" % i for i in ids]
        listing = ["/runs?limit=20"]
        base, s = server.url, args.seconds
        print("%d finished runs of %s; wrk for %d s each" % (len(ids), harness.TINY_RUN, s))
        print("  GET /runs?limit=20 alone           ",
              figures(start_wrk(base, listing, s, 2, 32, script)))
        print("  GET /runs/<id>/series, every run    ",
              figures(start_wrk(base, series, s, 2, 32, script)))
        both = [start_wrk(base, listing, s, 1, 16, script),
                start_wrk(base, series, s, 1, 16, script)]
        time.sleep(0.1)
        print("  at once: GET /runs?limit=20        ", figures(both[0]))
        print("           GET /runs/<id>/series      ", figures(both[1]))
        print("  GET /runs/<id>/network, every run   ",
              figures(start_wrk(base, network, s, 2, 32, script)))
        harness.check(server.stop() == 0, "the server did not stop cleanly")
    finally:
        if server.alive():
            server.kill9()


if __name__ == "__main__":
    try:
        main()
    except harness.Failure as failure:
        print("FAIL: %s" % failure, file=sys.stderr)
        sys.exit(1)
