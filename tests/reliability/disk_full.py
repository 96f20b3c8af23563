#!/usr/bin/python3
"""Disk full: the data directory on a small tmpfs fills during a run.

  disk_full.py --server PATH/granular-server [--size-mib 10]

1. A first run succeeds on the small disk: its run file, texture and bed are the "other
   data" that must come out untouched.
2. A filler leaves less room than a run file needs; a run of another bed is queued: it must
   end failed with an error that says the disk is full, and leave no temporary file.
3. The disk completely full while a run runs: POST /runs is either refused (503 +
   Retry-After, problem+json) or accepted; then a kill -9, and a restart on the full disk: the
   server starts and serves, the interrupted run waits (it cannot even be queued again).
4. Throughout, the service answers: /healthz, GET /runs, the first run's texture.
5. The filler removed: the interrupted run is queued again and succeeds, an accepted run ends,
   a new run succeeds; after a kill -9 and a restart the database passes PRAGMA
   integrity_check and every run is still there.

Needs root for mount(8) (exit 77, skipped, otherwise)."""
import argparse
import hashlib
import os
import shutil
import sqlite3
import subprocess
import sys
import time

import harness
from harness import check, log


def sha256(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def free_bytes(path):
    stat = os.statvfs(path)
    return stat.f_bavail * stat.f_frsize


def fill(path, leave_bytes):
    """Grows the filler file until `leave_bytes` (or less) are free on the disk of `path`."""
    filler = os.path.join(path, "filler")
    with open(filler, "ab") as f:
        block = b"\0" * 65536
        while free_bytes(path) > leave_bytes:
            want = free_bytes(path) - leave_bytes
            try:
                f.write(block[:max(4096, min(len(block), want))])
                f.flush()
            except OSError:
                break
    return filler


def integrity(database):
    connection = sqlite3.connect("file:%s?mode=ro" % database, uri=True, timeout=30)
    try:
        return connection.execute("PRAGMA integrity_check").fetchone()[0]
    finally:
        connection.close()


def run():
    parser = argparse.ArgumentParser()
    parser.add_argument("--server", required=True)
    parser.add_argument("--size-mib", type=int, default=10)
    args = parser.parse_args()

    work = harness.work_dir("disk-full")
    mount_point = os.path.join(work, "small-disk")
    os.makedirs(mount_point)
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=%dm" % args.size_mib, "tmpfs",
                              mount_point], capture_output=True, text=True)
    if mounted.returncode != 0:
        log("SKIP: cannot mount a tmpfs here (%s)" % mounted.stderr.strip())
        shutil.rmtree(work)
        sys.exit(77)
    server = None
    try:
        data = os.path.join(mount_point, "data")
        server = harness.Server(args.server, data, harness.web_dir(work), ["--workers", "1"],
                                log_path=os.path.join(work, "server.log")).start()
        client = server.client()
        answers = {}

        def call(method, path, body=None):
            answer = client.request(method, path, body)
            answers[answer.status] = answers.get(answer.status, 0) + 1
            check(answer.status < 500 or (method == "POST" and answer.status == 503),
                  "%s %s answered %d: %s" % (method, path, answer.status, answer.body[:300]))
            return answer

        def still_serving(first_id, first_texture):
            check(call("GET", "/healthz").status == 200, "healthz")
            check(call("GET", "/runs").status == 200, "GET /runs")
            texture = call("GET", "/runs/%s/texture" % first_id)
            check(texture.status == 200 and texture.body == first_texture,
                  "the first run's texture changed or is gone")

        log("== a first run on the %d MiB disk" % args.size_mib)
        first = call("POST", "/runs", dict(harness.TINY_RUN, name="before the disk fills"))
        check(first.status == 202, "POST: %d" % first.status)
        first_id = first.json()["id"]
        done = harness.wait_terminal(client, [first_id], 300)[first_id]
        check(done["status"] == "succeeded", "the first run %s" % done["status"])
        first_texture = call("GET", "/runs/%s/texture" % first_id).body
        protected = [os.path.join(data, "runs", first_id + ".h5")]
        beds = os.path.join(data, "beds")
        protected += [os.path.join(beds, n) for n in os.listdir(beds)
                      if os.path.isfile(os.path.join(beds, n))]  # not the uploads' folder
        digests = {p: sha256(p) for p in protected}
        run_size = os.path.getsize(protected[0])
        log("   run file %d KiB, %d KiB free" % (run_size // 1024, free_bytes(mount_point) // 1024))

        log("== the disk fills during a run (another seed: a new bed, then its run file)")
        filler = fill(mount_point, run_size // 3)
        log("   filler leaves %d KiB" % (free_bytes(mount_point) // 1024))
        second = call("POST", "/runs", dict(harness.TINY_RUN, seed=7, name="the disk fills"))
        check(second.status == 202, "POST while space is short: %d" % second.status)
        second_id = second.json()["id"]
        failed = harness.wait_terminal(client, [second_id], 300)[second_id]
        check(failed["status"] == "failed", "the run on a full disk is %s" % failed["status"])
        error = failed.get("error") or ""
        check("disk is full" in error, "the error does not say the disk is full: %r" % error)
        log("   failed as it should: %s" % error)
        leftovers = [n for d in ("runs", "beds") for n in os.listdir(os.path.join(data, d))
                     if n.endswith(".partial")]
        check(not leftovers, "temporary files left: %s" % leftovers)
        check(not os.path.exists(os.path.join(data, "runs", second_id + ".h5")),
              "a failed run has a run file")
        still_serving(first_id, first_texture)

        log("== the disk completely full while a run runs")
        slow = call("POST", "/runs", dict(harness.SHORT_RUN, tilt_rate=0.00001,
                                          name="interrupted on a full disk"))
        check(slow.status == 202, "POST of the slow run: %d" % slow.status)
        slow_id = slow.json()["id"]
        deadline = time.monotonic() + 120
        while client.get_json("/runs/" + slow_id)["status"] != "running":
            check(time.monotonic() < deadline, "the slow run did not start")
            time.sleep(0.02)
        fill(mount_point, 0)
        full = call("POST", "/runs", dict(harness.TINY_RUN, seed=8, name="no room at all"))
        accepted = []
        if full.status == 503:
            check(full.header("Retry-After"), "503 without Retry-After")
            check(full.header("Content-Type").startswith("application/problem+json"),
                  "503 is not problem+json")
            log("   POST refused: 503, Retry-After %s: %s" %
                (full.header("Retry-After"), full.json()["detail"]))
        else:
            check(full.status == 202, "POST on a full disk: %d" % full.status)
            accepted.append(full.json()["id"])
            log("   POST accepted (the database had room): run %s" % accepted[-1])
        for _ in range(20):
            still_serving(first_id, first_texture)
        server.kill9()
        server.start()
        client = server.client()
        log("   killed during the run, restarted on the full disk: serving")
        still_serving(first_id, first_texture)
        waiting = client.get_json("/runs/" + slow_id)["status"]
        check(waiting in ("running", "queued"), "the interrupted run is %s" % waiting)
        time.sleep(1.5)  # the worker meets the full disk meanwhile
        still_serving(first_id, first_texture)

        log("== room again: pending runs end, a new run succeeds")
        os.remove(filler)
        for run_id, resource in harness.wait_terminal(client, accepted, 300).items():
            check(resource["status"] in ("succeeded", "failed"),
                  "run %s ended %s" % (run_id, resource["status"]))
        resumed = harness.wait_terminal(client, [slow_id], 300)[slow_id]
        check(resumed["status"] == "succeeded" and resumed["attempts"] >= 2,
              "the interrupted run: %s after %d attempt(s)" %
              (resumed["status"], resumed["attempts"]))
        log("   the interrupted run succeeded at attempt %d" % resumed["attempts"])
        third = call("POST", "/runs", dict(harness.TINY_RUN, seed=9, name="after the disk fills"))
        check(third.status == 202, "POST after the disk emptied: %d" % third.status)
        third_id = third.json()["id"]
        done = harness.wait_terminal(client, [third_id], 300)[third_id]
        check(done["status"] == "succeeded", "the run after the disk emptied: %s" % done["status"])
        for path, digest in digests.items():
            check(sha256(path) == digest, "%s changed" % path)
            check(subprocess.run(["h5ls", "-r", path], capture_output=True).returncode == 0,
                  "%s does not open" % path)

        log("== kill -9 and restart: the database is intact, every run is there")
        expected = {first_id, second_id, third_id, slow_id, *accepted}
        server.kill9()
        server.start()
        client = server.client()
        check(integrity(os.path.join(data, "runs.sqlite3")) == "ok", "integrity_check")
        present = {r["id"]: r["status"] for r in harness.all_runs(client)}
        check(expected <= set(present), "runs lost: %s" % (expected - set(present)))
        check(present[first_id] == "succeeded" and present[third_id] == "succeeded"
              and present[slow_id] == "succeeded" and present[second_id] == "failed",
              "statuses changed: %s" % present)
        still_serving(first_id, first_texture)
        server.stop()
        server = None
        log("disk full: passed; answers by status %s; runs lost: 0" %
            dict(sorted(answers.items())))
    finally:
        if server is not None:
            server.kill9()
        subprocess.run(["umount", "-l", mount_point])
    shutil.rmtree(work)


if __name__ == "__main__":
    harness.main(run)
