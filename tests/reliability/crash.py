#!/usr/bin/python3
"""The crash suite: granular-server killed with SIGKILL, again and again, on one data directory.

A driver submits runs over time (tiny ones whose beds are rained or taken from the cache, ones
that write many snapshots, SHORT_RUN-like ones of a second or two), cancels a few, and kills the
server at moments of five kinds, cycling through them:
  queued              right after a POST answered 202, while every worker is busy;
  running             a random delay while a run is running;
  writing HDF5        strace injects SIGKILL at the K-th pwrite64 of a thread (K in 40..280: the
                      worker's thread is then inside a run or bed file; the .partial it leaves
                      behind is the evidence);
  committing a state  strace injects SIGKILL at the K-th pwrite64 of a thread to the SQLite WAL;
  moving a file into place   strace injects SIGKILL at the K-th rename of a thread.
(strace counts the K-th call per thread; a kill it injects may land at start-up, in the
re-queueing commit, or during the checks: it counts as a kill of its kind all the same.)

After every kill the server starts again on the same directory, and the suite checks: the
database passes PRAGMA integrity_check; every run answered 202 is listed exactly once; no two
runs share a name (each POST has a unique one); a run is listed without a 202 only if its POST
had no answer ("in doubt"), and each such POST, sent again with its Idempotency-Key after the
restart, is answered with the run the first made or makes it then, never a second; every *.h5 in DATA/runs and DATA/beds opens (h5ls -r); every
succeeded run has its file and its texture; a finished run stays as it was; no .partial file of
a dead process is left after start-up. At the end every run must be succeeded, or cancelled if
and only if the driver's cancel was answered 200; the server must stop on SIGTERM with 0.

The checkpoint kind (--checkpoint-kills N, after the kinds above, on a data directory of its
own): a run of some seconds is checkpointed every second (--checkpoint-interval 1); the
server is killed at random moments of its tilt and, one kill in two, in the middle of a
checkpoint write (when the checkpoint's .partial appears), then started again, on one or two
threads per run in turn. After each restart the run must resume (not restart) from the
checkpoint left in place (the run's checkpoint.resumed_from_step is that file's step), the
work lost must be at most one interval (the kill came at most interval + 0.5 s after that
file was complete: the interval, then the next write cut short), and the .partial is gone; at the end the run's texture document and series
must be byte for byte those of the same run uninterrupted.

  usage: crash.py --server PATH/granular-server [--kills N] [--checkpoint-kills N] [--seed S]
Standard library only; needs strace and h5ls (hdf5-tools). Exit 0 only if every check held.
"""
import argparse
import collections
import http.client
import json
import os
import random
import re
import shutil
import sqlite3
import subprocess
import sys
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import harness  # noqa: E402
from harness import Failure, check, log  # noqa: E402

KINDS = ("queued", "running", "writing HDF5", "committing a state", "moving a file into place")
PARTIAL = re.compile(r"\.(\d+)-\d+-\d+\.partial$")

# Generous bounds: the suite also runs against an ASan build, 3-5 times slower.
TRIGGER_TIMEOUT = 90  # s to wait for a kill's moment (a running run, an injected kill)
START_TIMEOUT = 90
FINAL_TIMEOUT = 600  # s for the last server to finish every run


class ServerDied(Exception):
    """The server went away while the suite talked to it (an injected kill)."""


def once(port, method, path, body=None, timeout=60, headers=None):
    """One request on a fresh connection, never retried (a retried POST could create a run
    twice). Returns (sent, response): sent is False when the connection was refused, the
    response None when the request went out but no answer came back."""
    connection = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    try:
        connection.connect()
    except OSError:
        connection.close()
        return False, None
    try:
        headers = dict(headers or {})
        data = None
        if body is not None:
            data = json.dumps(body)
            headers["Content-Type"] = "application/json"
        connection.request(method, path, body=data, headers=headers)
        answer = connection.getresponse()
        payload = answer.read()
        return True, harness.Response(answer.status,
                                      {k.lower(): v for k, v in answer.getheaders()}, payload)
    except (OSError, http.client.HTTPException):
        return True, None
    finally:
        connection.close()


def pid_alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class Suite:
    def __init__(self, binary, kills, seed):
        self.binary, self.kills_wanted, self.seed = binary, kills, seed
        self.rng = random.Random(seed)
        self.work = harness.work_dir("crash")
        self.data = os.path.join(self.work, "data")
        self.web = harness.web_dir(self.work)
        self.log_path = os.path.join(self.work, "server.log")
        self.runs_dir = os.path.join(self.data, "runs")
        self.beds_dir = os.path.join(self.data, "beds")
        self.db_path = os.path.join(self.data, "runs.sqlite3")
        self.server = None
        self.lock = threading.Lock()
        self.counter = 0
        self.fresh_seed = 1000
        # What the driver knows, by run name (each POST has its own) and by id.
        self.submitted = {}  # name -> body
        self.accepted = {}  # name -> id (answered 202)
        self.in_doubt = set()  # names POSTed without an answer, not yet looked for
        self.retried_replayed = 0  # POSTs in doubt sent again: answered with the first's run
        self.retried_created = 0  # ... answered with a run made by the retry
        self.doubt_present = {}  # name -> id: in doubt, found recorded (then tracked)
        self.doubt_absent = set()  # in doubt, found not recorded: must never appear
        self.refused = {}  # name -> why (429, connection refused): must never appear
        self.cancel_tried = set()
        self.cancel_ok = set()  # ids whose cancel answered 200
        self.cancel_doubt = set()  # ids whose cancel had no answer
        self.cancel_409 = set()
        self.terminal_seen = {}  # id -> the finished status first seen
        self.interrupted = set()  # ids found running in the database after a kill
        self.problems = []  # failures seen by the submitter thread
        self.checked_files = {}  # path -> stat key of the version h5ls opened
        self.h5_checks = 0
        self.textures_checked = set()
        self.kills = []  # dicts: kind, detail, queued, running, in_doubt
        self.hdf5_cut = 0  # "writing HDF5" kills that left a temporary file
        self.starts = 0
        self.submitter = None
        self.submitter_stop = None
        self.kind_queue = []

    # ---- runs and their parameters -----------------------------------------------------------

    def next_name(self):
        with self.lock:
            self.counter += 1
            return "crash-%04d" % self.counter

    def tiny(self, rng, heavy=False):
        with self.lock:
            if rng.random() < 0.15:  # a bed never seen: it is rained and written to the cache
                self.fresh_seed += 1
                seed = self.fresh_seed
            else:
                seed = rng.choice((1, 2, 3, 4))
        params = dict(harness.TINY_RUN, seed=seed, grains=rng.choice((120, 150)))
        if heavy:  # 150 snapshots: a run file of a few MB, some tens of ms to write
            params["snapshot_every"] = 0.02
        return params

    def short(self, rng):
        params = dict(harness.SHORT_RUN, seed=rng.choice((1, 2)))
        if rng.random() < 0.5:
            params["tilt_rate"] = 0.00002  # about half as long again
        return params

    def random_params(self, rng):
        draw = rng.random()
        if draw < 0.15:
            return self.short(rng)
        return self.tiny(rng, heavy=draw < 0.4)

    def post(self, params, port=None):
        """POST /runs with a fresh name; the run's id if it was answered 202. Threads pass the
        port: self.server may be gone by the time they use it."""
        port = port or self.server.port
        name = self.next_name()
        body = dict(params, name=name)
        with self.lock:
            self.submitted[name] = body
        # The name is unique to the POST: it is its Idempotency-Key too.
        sent, answer = once(port, "POST", "/runs", body, headers={"Idempotency-Key": name})
        with self.lock:
            if answer is None:
                if sent:
                    self.in_doubt.add(name)
                else:
                    self.refused[name] = "connection refused"
                return None
            if answer.status == 202:
                run_id = answer.json()["id"]
                self.accepted[name] = run_id
                return run_id
            if answer.status == 429:
                self.refused[name] = "429"
                return None
            self.problems.append("POST /runs %s: %d %s" % (name, answer.status, answer.body[:300]))
            return None

    def retry_in_doubt(self):
        """Sends every POST in doubt again with its key: the server must answer with the run the
        first one made if it was recorded (replayed), or make it now, and never make two."""
        with self.lock:
            names = sorted(self.in_doubt)
        for name in names:
            with self.lock:
                body = self.submitted[name]
            _, answer = once(self.server.port, "POST", "/runs", body,
                             headers={"Idempotency-Key": name})
            if answer is None or answer.status != 202:
                continue  # still in doubt: the listing decides, as without a key
            with self.lock:
                self.in_doubt.discard(name)
                self.accepted[name] = answer.json()["id"]
                replayed = answer.headers.get("idempotent-replayed") == "true"
                self.retried_replayed += replayed
                self.retried_created += not replayed

    def cancel(self, port, run_id):
        with self.lock:
            self.cancel_tried.add(run_id)
        sent, answer = once(port, "POST", "/runs/%s/cancel" % run_id)
        with self.lock:
            if answer is None:
                if sent:
                    self.cancel_doubt.add(run_id)
            elif answer.status == 200:
                self.cancel_ok.add(run_id)
            elif answer.status == 409:
                self.cancel_409.add(run_id)
            else:
                self.problems.append("POST /runs/%s/cancel: %d %s" %
                                     (run_id, answer.status, answer.body[:300]))

    def counts(self, port=None):
        """The server's run counts from /healthz; None if it did not answer."""
        _, answer = once(port or self.server.port, "GET", "/healthz", timeout=30)
        if answer is None or answer.status != 200:
            return None
        return answer.json()["runs"]

    def cancel_some(self, port, rng):
        _, answer = once(port, "GET", "/runs?limit=100&status=queued,running")
        if answer is None or answer.status != 200:
            return
        with self.lock:
            ours = set(self.accepted.values())
            candidates = [r["id"] for r in answer.json()["runs"]
                          if r["id"] in ours and r["id"] not in self.cancel_tried]
        if candidates:
            self.cancel(port, rng.choice(candidates))

    # ---- the background submitter ------------------------------------------------------------

    def start_submitter(self, backlog=3, cancel_rate=0.04):
        stop = threading.Event()
        rng = random.Random(self.rng.random())
        port = self.server.port

        def loop():
            try:
                while not stop.is_set():
                    counts = self.counts(port)
                    if counts is None:
                        return  # the server is gone
                    if counts["queued"] < backlog:
                        self.post(self.random_params(rng), port)
                    if rng.random() < cancel_rate:
                        self.cancel_some(port, rng)
                    stop.wait(rng.uniform(0.05, 0.3))
            except Exception as error:  # a bug of the suite: reported, not swallowed
                with self.lock:
                    self.problems.append("submitter: %r" % error)

        self.submitter_stop = stop
        self.submitter = threading.Thread(target=loop, daemon=True)
        self.submitter.start()

    def stop_submitter(self):
        if self.submitter is not None:
            self.submitter_stop.set()
            self.submitter.join(timeout=120)
            check(not self.submitter.is_alive(), "the submitter thread did not stop")
            self.submitter = None

    def raise_problems(self):
        with self.lock:
            if self.problems:
                raise Failure("; ".join(self.problems[:5]))

    # ---- the server ----------------------------------------------------------------------------

    def start_server(self, workers, wrapper=()):
        """Starts the server; False if an injected SIGKILL ended it during start-up."""
        self.server = harness.Server(self.binary, self.data, self.web,
                                     args=["--workers", str(workers)], wrapper=list(wrapper),
                                     log_path=self.log_path)
        self.starts += 1
        self.pid = None
        try:
            self.server.start(timeout=START_TIMEOUT)
            self.pid = self.server.server_pid
        except Failure:
            process = self.server.process
            code = process.poll() if process is not None else None
            if wrapper and code in (-9, 137):
                self.server.kill9()
                return False
            self.server.kill9()
            raise
        return True

    def wait_dead(self, seconds):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            if self.server.process.poll() is not None:
                return True
            time.sleep(0.005)
        return False

    def injected_death(self):
        """True if the server is dead of the SIGKILL strace injected; a Failure if it died
        otherwise (a crash of its own); False if it is alive."""
        process = self.server.process
        if process is None or process.poll() is None:
            return False
        if self.server.wrapper and process.returncode in (-9, 137):
            return True
        raise Failure("the server exited by itself (exit code %s)" % process.returncode)

    def expect_alive(self, where):
        check(not self.injected_death(), "the server died (injected) %s" % where)

    def guard(self, function, *args):
        """Calls function; a connection error because strace killed the server becomes
        ServerDied, one because it died otherwise a Failure."""
        try:
            return function(*args)
        except (OSError, http.client.HTTPException) as error:
            self.wait_dead(5)
            if self.injected_death():
                raise ServerDied()
            raise Failure("the server did not answer (%r) though it is alive" % error)

    def kill_now(self, where):
        """The planned SIGKILL: the server must still be alive (a crash of its own is a bug)."""
        self.expect_alive(where)
        self.server.kill9()

    # ---- the kills -----------------------------------------------------------------------------

    def next_kind(self):
        if not self.kind_queue:
            self.kind_queue = list(KINDS)
            self.rng.shuffle(self.kind_queue)
        return self.kind_queue.pop(0)

    def record_kill(self, kind, detail, watched=None):
        """The server is dead (or is killed now): reap it, stop the driver, note the moment."""
        if self.server is not None:
            self.server.kill9()
            self.server = None
        self.stop_submitter()
        states = collections.Counter()
        note = ""
        try:
            # Read-only: this connection neither checkpoints nor removes the WAL on close.
            db = sqlite3.connect("file:%s?mode=ro" % self.db_path, uri=True, timeout=10)
            try:
                rows = db.execute("SELECT id, status FROM runs").fetchall()
            finally:
                db.close()
            for run_id, status in rows:
                states[status] += 1
                if status == "running":
                    self.interrupted.add(run_id)
                if run_id == watched:
                    note = " (that run was %s)" % status
        except sqlite3.Error as error:
            note = " (database not readable after the kill: %s)" % error
        with self.lock:
            doubt = len(self.in_doubt)
        entry = {"kind": kind, "detail": detail + note, "queued": states["queued"],
                 "running": states["running"], "in_doubt": doubt}
        self.kills.append(entry)
        log("kill %2d/%d  %-24s %s: queued %d, running %d, POSTs in doubt %d" %
            (len(self.kills), self.kills_wanted, kind, entry["detail"], entry["queued"],
             entry["running"], doubt))

    def wait_running(self):
        """Until a run is running (one is queued if none is waiting)."""
        counts = self.counts()
        self.expect_alive("before a kill")
        check(counts is not None, "GET /healthz did not answer")
        if counts["queued"] + counts["running"] == 0:
            self.post(self.short(self.rng))
        deadline = time.monotonic() + TRIGGER_TIMEOUT
        while time.monotonic() < deadline:
            counts = self.counts()
            self.expect_alive("before a kill")
            if counts is not None and counts["running"] >= 1:
                return
            time.sleep(0.02)

    def busy(self):
        """The driver submits (and cancels) for a while before the moment of a kill."""
        self.start_submitter()
        time.sleep(self.rng.uniform(0.5, 3.5))
        self.expect_alive("while the driver submitted runs")

    def kill_queued(self):
        self.busy()
        self.wait_running()  # the one worker is busy for a while: the next run waits
        run_id = self.post(self.tiny(self.rng))
        self.kill_now("before the kill of a queued run")
        self.record_kill("queued", "right after the 202 of %s" % run_id, watched=run_id)

    def kill_running(self):
        self.busy()
        self.wait_running()
        delay = self.rng.uniform(0.05, 1.5)
        time.sleep(delay)
        detail = "%.2f s after a run was seen running" % delay
        if self.rng.random() < 0.5:
            # POSTs on their way when the server dies: answered, lost, or recorded unanswered.
            posters = []
            for _ in range(self.rng.randint(1, 3)):
                posters.append(threading.Thread(target=self.post,
                                                args=(self.tiny(self.rng), self.server.port)))
                posters[-1].start()
                time.sleep(self.rng.uniform(0.0, 0.002))
            time.sleep(self.rng.uniform(0.0, 0.002))
            self.kill_now("before the kill of a running run")
            for poster in posters:
                poster.join(timeout=60)
            detail += ", %d POST(s) sent just before" % len(posters)
        else:
            self.kill_now("before the kill of a running run")
        self.record_kill("running", detail)

    def own_partials(self, pid):
        found = []
        for folder in (self.runs_dir, self.beds_dir):
            try:
                names = os.listdir(folder)
            except FileNotFoundError:
                continue
            for name in names:
                match = PARTIAL.search(name)
                if match and int(match.group(1)) == pid:
                    found.append(os.path.join(folder, name))
        return found

    def kill_injected(self, kind, k):
        pid = self.pid
        self.start_submitter()
        if self.wait_dead(TRIGGER_TIMEOUT) and self.injected_death():
            detail = "strace: SIGKILL at call %d of a thread" % k
            if kind == "writing HDF5":
                # The evidence that the kill cut a write short: its temporary file is left.
                left = [os.path.relpath(p, self.data) for p in self.own_partials(pid)]
                detail += ", left %s" % (left[0] if left else "no .partial (a WAL write)")
                self.hdf5_cut += bool(left)
            self.record_kill(kind, detail)
        else:
            self.kill_now("while waiting for the injected kill")
            self.record_kill(kind, "strace: call %d never came within %d s (killed anyway)" %
                             (k, TRIGGER_TIMEOUT))

    def wrapper_for(self, kind):
        if kind == "writing HDF5":
            # HDF5 writes a run file in some hundreds of pwrite64 calls on the worker's thread,
            # after a handful to the WAL: the K-th lands inside a run or bed file.
            k = self.rng.randint(40, 280)
            return k, ["strace", "-f", "-qq", "-o", "/dev/null", "-e", "trace=pwrite64",
                       "-e", "inject=pwrite64:signal=SIGKILL:when=%d" % k]
        if kind == "committing a state":
            k = self.rng.randint(1, 40)
            return k, ["strace", "-f", "-qq", "-o", "/dev/null",
                       "-P", self.db_path + "-wal", "-e", "trace=pwrite64,write",
                       "-e", "inject=pwrite64:signal=SIGKILL:when=%d" % k]
        if kind == "moving a file into place":
            k = self.rng.randint(1, 3)
            return k, ["strace", "-f", "-qq", "-o", "/dev/null", "-e", "trace=/^rename",
                       "-e", "inject=/^rename:signal=SIGKILL:when=%d" % k]
        return None, []

    # ---- the checks ----------------------------------------------------------------------------

    def check_database(self):
        db = sqlite3.connect("file:%s?mode=ro" % self.db_path, uri=True, timeout=30)
        try:
            result = db.execute("PRAGMA integrity_check").fetchall()
        finally:
            db.close()
        check(result == [("ok",)], "PRAGMA integrity_check: %r" % result[:5])

    def check_partials(self):
        """No temporary file of a dead writer survives the start-up sweep."""
        mine = self.pid
        for folder in (self.runs_dir, self.beds_dir):
            for name in sorted(os.listdir(folder)) if os.path.isdir(folder) else []:
                match = PARTIAL.search(name)
                if not match:
                    continue
                pid = int(match.group(1))
                check(pid == mine or pid_alive(pid),
                      "%s: a .partial of the dead process %d is still there after start-up" %
                      (os.path.join(folder, name), pid))

    def check_h5(self, path, is_run):
        try:
            stat = os.stat(path)
        except FileNotFoundError:
            return
        key = (stat.st_ino, stat.st_size, stat.st_mtime_ns)
        if self.checked_files.get(path) == key:
            return
        listing = subprocess.run(["h5ls", "-r", path], stdout=subprocess.PIPE,
                                 stderr=subprocess.STDOUT, timeout=120)
        if listing.returncode != 0:
            try:
                if os.stat(path).st_ino != stat.st_ino:
                    return self.check_h5(path, is_run)  # replaced meanwhile: the new one
            except FileNotFoundError:
                return  # removed meanwhile (a cancelled run)
            raise Failure("h5ls -r %s: exit %d: %s" %
                          (path, listing.returncode,
                           listing.stdout[-400:].decode(errors="replace").strip()))
        if is_run:
            check(b"\n/texture " in listing.stdout,
                  "%s opens but has no /texture group" % path)
        self.h5_checks += 1
        self.checked_files[path] = key

    def check_files(self):
        for folder, is_run in ((self.runs_dir, True), (self.beds_dir, False)):
            for name in sorted(os.listdir(folder)) if os.path.isdir(folder) else []:
                if name.endswith(".h5"):
                    # A checkpoint (written at a shutdown) opens too, but has no texture.
                    self.check_h5(os.path.join(folder, name),
                                  is_run and not name.endswith(".checkpoint.h5"))

    def check_runs(self, every_texture=False):
        client = self.server.client()
        try:
            runs = self.guard(harness.all_runs, client)
            ids = collections.Counter(r["id"] for r in runs)
            names = collections.Counter(r["name"] for r in runs)
            check(all(n == 1 for n in ids.values()),
                  "a run listed twice: %s" % [i for i, n in ids.items() if n > 1][:5])
            check(all(n == 1 for n in names.values()),
                  "runs sharing a name (one POST recorded twice?): %s" %
                  [(name, [r["id"] for r in runs if r["name"] == name])
                   for name, n in names.items() if n > 1][:5])
            by_name = {r["name"]: r for r in runs}
            with self.lock:
                for name, run_id in self.accepted.items():
                    check(name in by_name, "run %s (%s) was answered 202 but is not listed: "
                          "lost" % (run_id, name))
                    check(by_name[name]["id"] == run_id,
                          "run %s was answered 202 as %s but is listed as %s" %
                          (name, run_id, by_name[name]["id"]))
                for name, run in by_name.items():
                    if name in self.accepted:
                        continue
                    if name in self.doubt_present:
                        check(self.doubt_present[name] == run["id"],
                              "run %s changed id: %s then %s" %
                              (name, self.doubt_present[name], run["id"]))
                    elif name in self.in_doubt:
                        self.doubt_present[name] = run["id"]
                    elif name in self.doubt_absent:
                        raise Failure("run %s (%s) was not recorded after the crash that "
                                      "interrupted its POST, yet is listed now" %
                                      (name, run["id"]))
                    elif name in self.refused:
                        raise Failure("run %s (%s) is listed though its POST was refused (%s)"
                                      % (name, run["id"], self.refused[name]))
                    else:
                        raise Failure("run %s (%s) was never submitted by this suite" %
                                      (name, run["id"]))
                for name in self.in_doubt:
                    if name not in by_name:
                        self.doubt_absent.add(name)
                self.in_doubt.clear()
            for run in runs:
                status = run["status"]
                before = self.terminal_seen.get(run["id"])
                check(before is None or before == status,
                      "run %s was %s and is now %s" % (run["id"], before, status))
                if status in harness.TERMINAL:
                    self.terminal_seen[run["id"]] = status
                if status != "succeeded":
                    continue
                path = os.path.join(self.runs_dir, run["id"] + ".h5")
                check(os.path.exists(path), "run %s is succeeded but %s is missing" %
                      (run["id"], path))
                if every_texture or run["id"] not in self.textures_checked:
                    answer = self.guard(client.request, "GET", "/runs/%s/texture" % run["id"])
                    check(answer.status == 200, "GET /runs/%s/texture: %d %s" %
                          (run["id"], answer.status, answer.body[:300]))
                    self.textures_checked.add(run["id"])
            return runs
        finally:
            client.close()

    def check_all(self, every_texture=False):
        """The checks after a start; False if the server died meanwhile (an injected kill)."""
        try:
            if self.injected_death():
                return False
            self.check_partials()
            self.check_database()
            self.retry_in_doubt()
            self.check_runs(every_texture)
            self.check_files()
            self.raise_problems()
        except ServerDied:
            return False
        return True

    # ---- the suite -----------------------------------------------------------------------------

    def run(self):
        start = time.monotonic()
        for tool in ("strace", "h5ls"):
            check(shutil.which(tool) is not None, "%s is not installed" % tool)
        probe = subprocess.run(["strace", "-f", "-qq", "-o", "/dev/null", "true"],
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, timeout=60)
        check(probe.returncode == 0, "strace cannot trace here: %s" %
              probe.stderr.decode(errors="replace").strip())
        while len(self.kills) < self.kills_wanted:
            kind = self.next_kind()
            k, wrapper = self.wrapper_for(kind)
            workers = 1 if kind in ("queued", "moving a file into place") else \
                self.rng.choice((1, 2))
            if not self.start_server(workers, wrapper):
                self.record_kill(kind, "strace: SIGKILL at call %d, during start-up" % k)
                continue
            if not self.check_all():
                self.record_kill(kind, "strace: SIGKILL at call %d, during the checks" % k)
                continue
            if kind == "queued":
                self.kill_queued()
            elif kind == "running":
                self.kill_running()
            else:
                self.kill_injected(kind, k)
            self.raise_problems()

        # The last server: it finishes everything.
        check(self.start_server(workers=2), "the last start failed")
        check(self.check_all(), "the server died during the last checks")
        with self.lock:
            tracked = set(self.accepted.values()) | set(self.doubt_present.values())
        client = self.server.client(timeout=120)
        done = harness.wait_terminal(client, tracked, FINAL_TIMEOUT)
        client.close()
        statuses = collections.Counter()
        rerun = 0
        not_rerun = []
        for run_id, run in sorted(done.items()):
            status = run["status"]
            statuses[status] += 1
            check(status != "failed", "run %s failed: %s" % (run_id, run.get("error")))
            if run_id in self.cancel_ok:
                check(status == "cancelled",
                      "run %s: its cancel was answered 200 but it is %s" % (run_id, status))
            elif run_id not in self.cancel_doubt:
                check(status == "succeeded",
                      "run %s is %s though the driver did not cancel it" % (run_id, status))
            if run_id in self.interrupted and status == "succeeded":
                if run.get("attempts", 0) > 1:
                    rerun += 1
                else:
                    not_rerun.append(run_id)
        check(self.check_all(every_texture=True), "the server died during the final checks")
        code = self.server.stop(timeout=60)
        self.server = None
        check(code == 0, "SIGTERM: exit code %s, expected 0" % code)
        leftovers = [n for d in (self.runs_dir, self.beds_dir) for n in os.listdir(d)
                     if n.endswith(".partial")]
        check(not leftovers, ".partial files left after a clean stop: %s" % leftovers[:5])
        succeeded = {i for i, r in done.items() if r["status"] == "succeeded"}
        self.orphans = sorted(n for n in os.listdir(self.runs_dir)
                              if n.endswith(".h5") and n[:-3] not in succeeded)
        elapsed = time.monotonic() - start
        self.summary(statuses, rerun, not_rerun, elapsed)

    def summary(self, statuses, rerun, not_rerun, elapsed):
        per_kind = collections.Counter(k["kind"] for k in self.kills)
        log("crash suite: %d kills, seed %d, %.1f s" % (len(self.kills), self.seed, elapsed))
        log("  kills per kind: " + ", ".join("%s %d" % (k, per_kind[k]) for k in KINDS))
        special = collections.Counter(k["kind"] + (" at start-up" if "start-up" in k["detail"]
                                                   else " during the checks")
                                      for k in self.kills
                                      if "start-up" in k["detail"] or "checks" in k["detail"])
        if special:
            log("    of which injected " + ", ".join("%s %d" % kv for kv in special.items()))
        log("    writing HDF5 kills that cut a file short (its .partial left): %d of %d" %
            (self.hdf5_cut, per_kind["writing HDF5"]))
        queued = [k["queued"] for k in self.kills]
        running = [k["running"] for k in self.kills]
        log("  at the kills: queued %d..%d (mean %.1f), running %d..%d (mean %.1f); "
            "%d kills with a run running" %
            (min(queued), max(queued), sum(queued) / len(queued), min(running), max(running),
             sum(running) / len(running), sum(1 for r in running if r)))
        log("  restarts %d; runs submitted %d, accepted %d, refused %d; POSTs in doubt %d "
            "(recorded %d, not recorded %d)" %
            (self.starts - 1, len(self.submitted), len(self.accepted), len(self.refused),
             len(self.doubt_present) + len(self.doubt_absent), len(self.doubt_present),
             len(self.doubt_absent)))
        log("  POSTs in doubt sent again with their Idempotency-Key: %d answered with the run "
            "the first had made, %d made by the retry (the first was not recorded)" %
            (self.retried_replayed, self.retried_created))
        log("  runs lost 0, duplicated 0; final: " +
            ", ".join("%s %d" % kv for kv in sorted(statuses.items())) +
            "; cancels answered 200: %d, 409: %d, in doubt: %d" %
            (len(self.cancel_ok), len(self.cancel_409), len(self.cancel_doubt)))
        log("  interrupted runs (running at a kill) that succeeded: %d with attempts > 1, %d "
            "not%s" % (rerun, len(not_rerun), (": " + ", ".join(not_rerun[:5])) if not_rerun
                       else ""))
        log("  files checked: %d HDF5 opens (h5ls -r; %d distinct files), %d textures; run "
            "files of no succeeded run left at the end: %d%s" %
            (self.h5_checks, len(self.checked_files), len(self.textures_checked),
             len(self.orphans), (" (" + ", ".join(self.orphans[:3]) + ")") if self.orphans
             else ""))

    def close(self, ok):
        self.submitter_stop and self.submitter_stop.set()
        if self.server is not None:
            self.server.kill9()
            self.server = None
        if ok:
            shutil.rmtree(self.work, ignore_errors=True)


# The run the checkpoint kind interrupts: about 5 s of tilt in a release build (16,200 steps),
# long enough for three kills a second apart and their resumes. Its tolerance and its bed are
# pinned: at the default tolerance (3e-4 between the snapshots' steps) the same run's tilt
# takes 3 s and can end before its later kills, and so does its tilt on the default deposit
# (two checkpoints in all): a quieter bed, whose steps converge sooner (2.5 s of tilt against
# this lattice drop's 7.6 s, measured side by side on a loaded machine).
CHECKPOINT_RUN = {"grains": 200, "width": 10, "seed": 7, "tilt_rate": 0.0015, "tolerance": 1e-4,
                  "preparation": "lattice_drop"}
CHECKPOINT_INTERVAL = 1  # s, --checkpoint-interval
KILLS_PER_RUN = 3


def checkpoint_step(path):
    """The tilt step a checkpoint file holds (its root attribute `step`), by h5dump."""
    dump = subprocess.run(["h5dump", "-a", "/step", path], stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, timeout=60)
    match = re.search(rb"\(0\): (\d+)", dump.stdout)
    check(dump.returncode == 0 and match is not None,
          "h5dump -a /step %s: %s" % (path, dump.stdout[-300:].decode(errors="replace")))
    return int(match.group(1))


class CheckpointSuite:
    """The checkpoint kind: kills in the tilt of a checkpointed run, and the run resumed."""

    def __init__(self, binary, kills, seed):
        self.binary, self.kills_wanted = binary, kills
        self.rng = random.Random("checkpoint:%d" % seed)
        self.work = harness.work_dir("crash-checkpoint")
        self.data = os.path.join(self.work, "data")
        self.web = harness.web_dir(self.work)
        self.log_path = os.path.join(self.work, "server.log")
        self.runs_dir = os.path.join(self.data, "runs")
        self.server = None
        self.starts = 0
        self.kills = []  # dicts: run, kind, step (resumed from), lost (s), threads

    def start(self):
        threads = 1 + self.starts % 2  # the result is the same bits on one or two
        self.server = harness.Server(
            self.binary, self.data, self.web, log_path=self.log_path,
            args=["--workers", "1", "--threads-per-run", str(threads),
                  "--checkpoint-interval", str(CHECKPOINT_INTERVAL)]).start(timeout=START_TIMEOUT)
        self.starts += 1
        return threads

    def post(self, name):
        client = self.server.client()
        answer = client.request("POST", "/runs", dict(CHECKPOINT_RUN, name=name),
                                headers={"Idempotency-Key": name})
        client.close()
        check(answer.status == 202, "POST /runs %s: %d %s" % (name, answer.status,
                                                             answer.body[:300]))
        return answer.json()["id"]

    def run_resource(self, run_id):
        client = self.server.client()
        try:
            return client.get_json("/runs/" + run_id)
        finally:
            client.close()

    def documents(self, run_id):
        client = self.server.client()
        try:
            texture = client.request("GET", "/runs/%s/texture" % run_id)
            series = client.request("GET", "/runs/%s/series" % run_id)
        finally:
            client.close()
        check(texture.status == 200 and series.status == 200,
              "run %s: texture %d, series %d" % (run_id, texture.status, series.status))
        return texture.body, series.body

    def partials(self, run_id):
        prefix = run_id + ".checkpoint.h5."
        return [n for n in os.listdir(self.runs_dir) if n.startswith(prefix) and
                n.endswith(".partial")]

    def wait_tilting(self, run_id, resumes, fresh=True):
        """Until the run is running and has resumed `resumes` times (and, if `fresh`, has a
        checkpoint written since this call in place); returns the resource."""
        checkpoint = os.path.join(self.runs_dir, run_id + ".checkpoint.h5")
        started = time.time() if fresh else 0
        deadline = time.monotonic() + TRIGGER_TIMEOUT
        while time.monotonic() < deadline:
            run = self.run_resource(run_id)
            check(run["status"] in ("queued", "running"),
                  "run %s is %s before its kills were done" % (run_id, run["status"]))
            fresh = os.path.exists(checkpoint) and os.stat(checkpoint).st_mtime >= started
            if run["status"] == "running" and run["checkpoint"]["resumes"] == resumes and fresh:
                return run
            time.sleep(0.02)
        raise Failure("run %s: no checkpoint of its tilt within %d s" % (run_id, TRIGGER_TIMEOUT))

    def kill(self, run_id, mid_write):
        """Kills the server at a random moment of the tilt or when a checkpoint write is under
        way; returns (kind, kill time)."""
        delay = self.rng.uniform(0.2, 1.2)
        deadline = time.monotonic() + delay + (3 * CHECKPOINT_INTERVAL if mid_write else 0)
        kind = "random moment"
        while time.monotonic() < deadline:
            if mid_write and time.monotonic() > deadline - 3 * CHECKPOINT_INTERVAL and \
                    self.partials(run_id):
                kind = "mid-write"
                break
            time.sleep(0.001 if mid_write else 0.01)
        if mid_write and kind != "mid-write":
            kind = "random moment (no write caught)"
        check(self.server.alive(), "the server died before its kill")
        killed_at = time.time()
        self.server.kill9()
        self.server = None
        return kind, killed_at

    def one_run(self, index, kills, reference):
        run_id = self.post("checkpointed-%d" % index)
        checkpoint = os.path.join(self.runs_dir, run_id + ".checkpoint.h5")
        for k in range(kills):
            self.wait_tilting(run_id, k)
            kind, killed_at = self.kill(run_id, mid_write=k % 2 == 1)
            left_partial = bool(self.partials(run_id))
            check(os.path.exists(checkpoint), "run %s: no checkpoint after the kill" % run_id)
            step = checkpoint_step(checkpoint)
            lost = killed_at - os.stat(checkpoint).st_mtime
            # One interval after the last write ended, plus the next write cut short.
            check(lost <= CHECKPOINT_INTERVAL + 0.5,
                  "run %s: the checkpoint in place was %.2f s old at the kill (interval %d s)" %
                  (run_id, lost, CHECKPOINT_INTERVAL))
            threads = self.start()
            run = self.wait_tilting(run_id, k + 1, fresh=False)
            check(run["checkpoint"]["resumed_from_step"] == step,
                  "run %s resumed from step %s, its checkpoint holds step %d" %
                  (run_id, run["checkpoint"]["resumed_from_step"], step))
            # The start-up sweep removed the killed write's .partial; one may be the new one's.
            check(all(PARTIAL.search(n).group(1) == str(self.server.server_pid)
                      for n in self.partials(run_id)),
                  "run %s: the .partial of the killed write is still there" % run_id)
            self.kills.append({"run": run_id, "kind": kind, "step": step, "lost": lost,
                               "threads": threads, "partial": left_partial})
        client = self.server.client(timeout=120)
        done = harness.wait_terminal(client, [run_id], FINAL_TIMEOUT)[run_id]
        client.close()
        check(done["status"] == "succeeded", "run %s is %s: %s" %
              (run_id, done["status"], done.get("error")))
        check(done["checkpoint"]["resumes"] == kills,
              "run %s resumed %d times for %d kills" % (run_id, done["checkpoint"]["resumes"],
                                                        kills))
        check(not os.path.exists(checkpoint), "run %s succeeded but kept its checkpoint" % run_id)
        texture, series = self.documents(run_id)
        check(texture == reference[0], "run %s: its texture document differs from the "
              "uninterrupted run's" % run_id)
        check(series == reference[1], "run %s: its series differs from the uninterrupted run's"
              % run_id)

    def run(self):
        start = time.monotonic()
        check(shutil.which("h5dump") is not None, "h5dump is not installed (hdf5-tools)")
        self.start()
        reference_id = self.post("uninterrupted")
        client = self.server.client(timeout=120)
        reference_run = harness.wait_terminal(client, [reference_id], FINAL_TIMEOUT)[reference_id]
        client.close()
        check(reference_run["status"] == "succeeded", "the uninterrupted run is %s" %
              reference_run["status"])
        written = reference_run["result"]["checkpoints"]["written"]
        check(written >= 3, "the uninterrupted run wrote %d checkpoints; several expected" %
              written)
        reference = self.documents(reference_id)
        index = 0
        while len(self.kills) < self.kills_wanted:
            index += 1
            self.one_run(index, min(KILLS_PER_RUN, self.kills_wanted - len(self.kills)),
                         reference)
        code = self.server.stop(timeout=60)
        self.server = None
        check(code == 0, "SIGTERM: exit code %s, expected 0" % code)
        kinds = collections.Counter(k["kind"] for k in self.kills)
        lost = [k["lost"] for k in self.kills]
        log("checkpoint kind: %d kills in the tilt of %d runs (%s), %.1f s" %
            (len(self.kills), index, ", ".join("%s %d" % kv for kv in sorted(kinds.items())),
             time.monotonic() - start))
        log("  uninterrupted run: %d checkpoints written (interval %d s), the largest write "
            "%.3f s, its state captured in at most %.4f s, %d bytes" %
            (written, CHECKPOINT_INTERVAL,
             reference_run["result"]["checkpoints"]["max_write_seconds"],
             reference_run["result"]["checkpoints"]["max_capture_seconds"],
             reference_run["result"]["checkpoints"]["last_bytes"]))
        log("  every kill resumed (not restarted) from the checkpoint in place, on 1 or 2 "
            "threads; work lost %.2f..%.2f s (mean %.2f); mid-write kills that left a "
            ".partial: %d" % (min(lost), max(lost), sum(lost) / len(lost),
                              sum(1 for k in self.kills if k["partial"])))
        log("  texture documents and series byte-identical to the uninterrupted run's: %d of %d"
            % (index, index))

    def close(self, ok):
        if self.server is not None:
            self.server.kill9()
            self.server = None
        if ok:
            shutil.rmtree(self.work, ignore_errors=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--server", required=True, help="path of granular-server")
    parser.add_argument("--kills", type=int, default=24)
    parser.add_argument("--checkpoint-kills", type=int, default=6)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    suite = Suite(os.path.abspath(args.server), args.kills, args.seed)
    checkpoints = CheckpointSuite(os.path.abspath(args.server), args.checkpoint_kills, args.seed)

    def run_checkpoints():
        ok = False
        try:
            checkpoints.run()
            ok = True
        except Failure as failure:
            raise Failure("checkpoint kind: %s (after %d kills; data kept in %s)" %
                          (failure, len(checkpoints.kills), checkpoints.work))
        finally:
            checkpoints.close(ok)

    def run():
        ok = False
        try:
            if args.kills > 0:
                suite.run()
            ok = True
        except Failure as failure:
            tail = ""
            try:
                with open(suite.log_path, errors="replace") as f:
                    tail = "".join(f.readlines()[-30:])
            except OSError:
                pass
            if tail:
                print("--- server log (last 30 lines of %s)\n%s---" % (suite.log_path, tail),
                      file=sys.stderr)
            raise Failure("%s (after %d kills; data kept in %s)" %
                          (failure, len(suite.kills), suite.work))
        finally:
            suite.close(ok)
        if args.checkpoint_kills > 0:
            run_checkpoints()

    harness.main(run)


if __name__ == "__main__":
    main()
