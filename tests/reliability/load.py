#!/usr/bin/python3
"""Load and concurrency: many clients submitting and polling at once against a small queue,
then wrk on the read endpoints.

  load.py --server PATH/granular-server [--clients 50] [--seconds 20] [--wrk-seconds 10]

Phase 1: `clients` threads, each on its own kept-alive connection, for `seconds`: POST a tiny
run (a name of its own), poll it and the list, again. The queue limit (8) is hit: those POSTs
must answer 429 with Retry-After and problem+json. No answer may be a 5xx; every accepted run
must end succeeded and be listed exactly once.
Phase 2: wrk (-t2 -c32) on GET /runs/<id>/texture, /runs/<id>, /runs and /healthz: requests per
second, p50 and p99, and no non-2xx answer nor socket error.
Prints the figures and the server's peak resident memory (VmHWM)."""
import argparse
import re
import subprocess
import threading
import time

import harness
from harness import check, log

QUEUE_LIMIT = 8


def percentile(values, fraction):
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(fraction * len(ordered)))]


class Tally:
    """What the clients saw, under one lock."""

    def __init__(self):
        self.lock = threading.Lock()
        self.statuses = {}
        self.latencies = []
        self.accepted = []
        self.problems = []

    def add(self, status, seconds):
        with self.lock:
            self.statuses[status] = self.statuses.get(status, 0) + 1
            self.latencies.append(seconds)

    def problem(self, text):
        with self.lock:
            self.problems.append(text)


def client_loop(server, index, deadline, tally):
    client = server.client(timeout=30)

    def timed(method, path, body=None):
        start = time.monotonic()
        answer = client.request(method, path, body)
        tally.add(answer.status, time.monotonic() - start)
        if answer.status >= 500:
            tally.problem("%s %s -> %d %s" % (method, path, answer.status, answer.body[:200]))
        return answer

    submitted = 0
    try:
        while time.monotonic() < deadline:
            answer = timed("POST", "/runs",
                           dict(harness.TINY_RUN, name="load-%d-%d" % (index, submitted)))
            submitted += 1
            if answer.status == 202:
                run_id = answer.json()["id"]
                with tally.lock:
                    tally.accepted.append(run_id)
                for _ in range(5):
                    timed("GET", "/runs/" + run_id)
                    timed("GET", "/runs?limit=20")
                    time.sleep(0.05)
            elif answer.status == 429:
                if not answer.header("Retry-After"):
                    tally.problem("429 without Retry-After")
                if not (answer.header("Content-Type") or "").startswith("application/problem+json"):
                    tally.problem("429 is not problem+json")
                # Retry-After says 30 s; a load test keeps the pressure on instead.
                time.sleep(0.2)
            else:
                tally.problem("POST /runs -> %d %s" % (answer.status, answer.body[:200]))
    except Exception as error:  # a refused or reset connection is a failure here too
        tally.problem("client %d: %r" % (index, error))
    finally:
        client.close()


def wrk(url, seconds):
    command = ["wrk", "-t2", "-c32", "-d%ds" % seconds, "--latency", url]
    output = subprocess.run(command, capture_output=True, text=True, check=True).stdout
    rps = float(re.search(r"Requests/sec:\s+([\d.]+)", output).group(1))

    def latency(label):
        match = re.search(r"^\s+%s\s+([\d.]+)(us|ms|s)\s*$" % label, output, re.M)
        scale = {"us": 1e-3, "ms": 1.0, "s": 1e3}[match.group(2)]
        return float(match.group(1)) * scale

    requests = int(re.search(r"(\d+) requests in", output).group(1))
    non_2xx = re.search(r"Non-2xx or 3xx responses: (\d+)", output)
    errors = re.search(r"Socket errors: (.*)", output)
    check(not non_2xx, "wrk %s: %s non-2xx answers" % (url, non_2xx and non_2xx.group(1)))
    check(not errors, "wrk %s: socket errors %s" % (url, errors and errors.group(1)))
    return {"requests": requests, "rps": rps, "p50": latency("50%"), "p99": latency("99%")}


def run():
    parser = argparse.ArgumentParser()
    parser.add_argument("--server", required=True)
    parser.add_argument("--clients", type=int, default=50)
    parser.add_argument("--seconds", type=float, default=20)
    parser.add_argument("--wrk-seconds", type=int, default=10)
    args = parser.parse_args()

    work = harness.work_dir("load")
    server = harness.Server(args.server, work + "/data", harness.web_dir(work),
                            ["--workers", "2", "--queue-limit", str(QUEUE_LIMIT)],
                            log_path=work + "/server.log").start()
    try:
        log("== %d clients submitting and polling for %g s (queue limit %d)" %
            (args.clients, args.seconds, QUEUE_LIMIT))
        tally = Tally()
        deadline = time.monotonic() + args.seconds
        threads = [threading.Thread(target=client_loop, args=(server, i, deadline, tally))
                   for i in range(args.clients)]
        started = time.monotonic()
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        elapsed = time.monotonic() - started
        check(not tally.problems, "%d problems, first: %s" % (len(tally.problems),
                                                           tally.problems[:3]))
        check(tally.statuses.get(429, 0) > 0, "the queue limit was never hit")
        total = sum(tally.statuses.values())
        log("   %d requests in %.1f s (%.0f/s): by status %s; p50 %.1f ms, p99 %.1f ms" %
            (total, elapsed, total / elapsed, dict(sorted(tally.statuses.items())),
             1e3 * percentile(tally.latencies, 0.5), 1e3 * percentile(tally.latencies, 0.99)))

        client = server.client()
        finished = harness.wait_terminal(client, tally.accepted, 600)
        bad = {i: r["status"] for i, r in finished.items() if r["status"] != "succeeded"}
        check(not bad, "accepted runs that did not succeed: %s" % bad)
        listed = [r["id"] for r in harness.all_runs(client)]
        check(len(listed) == len(set(listed)), "a run is listed twice")
        check(set(tally.accepted) == set(listed), "accepted and listed runs differ")
        log("   %d runs accepted, all succeeded, each listed once; %d POSTs answered 429" %
            (len(tally.accepted), tally.statuses.get(429, 0)))

        log("== wrk -t2 -c32 -d%ds on the read endpoints" % args.wrk_seconds)
        some_run = tally.accepted[0]
        for path in ("/runs/%s/texture" % some_run, "/runs/%s" % some_run, "/runs?limit=20",
                     "/healthz"):
            figures = wrk(server.url + path, args.wrk_seconds)
            log("   %-32s %8d requests  %8.0f req/s  p50 %6.2f ms  p99 %6.2f ms  non-2xx 0" %
                (path.replace(some_run, "<id>"), figures["requests"], figures["rps"],
                 figures["p50"], figures["p99"]))
        rss, peak = server.memory_kib()
        log("   server memory: %.1f MiB resident now, %.1f MiB peak (VmHWM)" %
            (rss / 1024, peak / 1024))
        check(server.stop() == 0, "the server did not stop cleanly")
        log("load: passed; 5xx answers: 0; runs lost: 0")
    finally:
        if server.alive():
            server.kill9()


if __name__ == "__main__":
    harness.main(run)
