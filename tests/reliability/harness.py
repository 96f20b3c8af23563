"""What the reliability suites share: a granular-server process on a free port, a small HTTP
client that never raises on an HTTP status, the server's memory from /proc, and waiting for
runs. Standard library only (Debian's /usr/bin/python3)."""
import http.client
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import urllib.parse

# Small runs, each well under a second or two in a release build (a few seconds under ASan).
# The service's plumbing, not the physics: a small bed at the coarse step is quick.
TINY_RUN = {"grains": 150, "width": 10, "tilt_rate": 0.02, "time_step": 0.02}
SHORT_RUN = {"grains": 20, "width": 4, "tilt_rate": 0.00003, "theta_max": 10, "series_every": 100}
TERMINAL = ("succeeded", "failed", "cancelled")


class Failure(Exception):
    """A broken promise of the service: the suite reports it and exits 1."""


def check(condition, message):
    if not condition:
        raise Failure(message)


def log(message):
    print(message, flush=True)


class Server:
    """granular-server on a free port of 127.0.0.1. `wrapper` (e.g. an strace command line)
    goes in front of the binary; `pid` is then the wrapper's, `server_pid` the server's."""

    def __init__(self, binary, data, web, args=(), env=None, wrapper=(), log_path=None):
        self.binary, self.data, self.web = binary, data, web
        self.args, self.env, self.wrapper = list(args), env, list(wrapper)
        self.log_path = log_path or os.path.join(data + "-logs", "server.log")
        self.process = None
        self.url = None
        self.port = None

    def start(self, timeout=60):
        os.makedirs(os.path.dirname(self.log_path), exist_ok=True)
        env = dict(os.environ)
        env.update(self.env or {})
        command = self.wrapper + [self.binary, "--port", "0", "--data", self.data, "--web",
                                  self.web] + self.args
        self.stderr = open(self.log_path, "ab")
        self.process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=self.stderr,
                                        env=env, start_new_session=True)
        deadline = time.monotonic() + timeout
        line = b""
        # The server prints one line on stdout once it accepts connections.
        os.set_blocking(self.process.stdout.fileno(), False)
        while time.monotonic() < deadline:
            chunk = self.process.stdout.read()
            if chunk:
                line += chunk
            if b"\n" in line:
                break
            if self.process.poll() is not None:
                raise Failure("the server exited at start-up (code %s); see %s" %
                              (self.process.returncode, self.log_path))
            time.sleep(0.02)
        text = line.decode(errors="replace").strip()
        check(text.startswith("listening on http://"), "no 'listening on' line: %r" % text)
        self.url = text[len("listening on "):]
        self.port = urllib.parse.urlsplit(self.url).port
        return self

    @property
    def pid(self):
        return self.process.pid

    @property
    def server_pid(self):
        """The granular-server process itself (the wrapper's child when there is a wrapper)."""
        if not self.wrapper:
            return self.process.pid
        for _ in range(200):
            children = _children(self.process.pid)
            if children:
                return children[0]
            time.sleep(0.01)
        raise Failure("the wrapper has no child process")

    def alive(self):
        return self.process is not None and self.process.poll() is None

    def kill9(self):
        """SIGKILL the server (and its wrapper), then reap it."""
        if self.process is None:
            return
        if self.wrapper and self.alive():
            try:
                os.kill(self.server_pid, signal.SIGKILL)
            except (ProcessLookupError, Failure):
                pass
        try:
            os.killpg(self.process.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self.process.wait(timeout=30)
        self.stderr.close()
        self.process = None

    def stop(self, timeout=15):
        """SIGTERM and wait; returns the exit code."""
        if self.process is None:
            return None
        # Through a wrapper (strace), the signal is for the server itself.
        os.kill(self.server_pid, signal.SIGTERM)
        try:
            code = self.process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.kill9()
            raise Failure("the server did not stop within %d s of SIGTERM" % timeout)
        self.stderr.close()
        self.process = None
        return code

    def memory_kib(self):
        """(VmRSS, VmHWM) of the server process in KiB."""
        values = {}
        with open("/proc/%d/status" % self.server_pid) as f:
            for line in f:
                key, _, rest = line.partition(":")
                if key in ("VmRSS", "VmHWM"):
                    values[key] = int(rest.split()[0])
        return values.get("VmRSS", 0), values.get("VmHWM", 0)

    def client(self, timeout=60):
        return Client("127.0.0.1", self.port, timeout)


def _children(pid):
    try:
        with open("/proc/%d/task/%d/children" % (pid, pid)) as f:
            return [int(p) for p in f.read().split()]
    except FileNotFoundError:
        return []


class Response:
    def __init__(self, status, headers, body):
        self.status, self.headers, self.body = status, headers, body

    def header(self, name):
        return self.headers.get(name.lower())

    def json(self):
        return json.loads(self.body)


class Client:
    """One kept-alive connection; reconnects when the server closed it. `headers` go with
    every request (an Authorization, say)."""

    def __init__(self, host, port, timeout=60, headers=None):
        self.host, self.port, self.timeout = host, port, timeout
        self.default_headers = dict(headers or {})
        self.connection = None

    def request(self, method, path, body=None, headers=None):
        headers = dict(self.default_headers, **(headers or {}))
        if isinstance(body, (dict, list)):
            body = json.dumps(body)
            headers.setdefault("Content-Type", "application/json")
        for attempt in (0, 1):
            if self.connection is None:
                self.connection = http.client.HTTPConnection(self.host, self.port,
                                                             timeout=self.timeout)
            try:
                self.connection.request(method, path, body=body, headers=headers)
                answer = self.connection.getresponse()
                data = answer.read()
                result = Response(answer.status,
                                  {k.lower(): v for k, v in answer.getheaders()}, data)
                if (answer.getheader("Connection") or "").lower() == "close":
                    self.close()
                return result
            except (ConnectionError, http.client.RemoteDisconnected, BrokenPipeError):
                # A kept-alive connection the server closed meanwhile: once more on a new one.
                self.close()
                if attempt == 1:
                    raise

    def get_json(self, path):
        answer = self.request("GET", path)
        check(answer.status == 200, "GET %s: %d %s" % (path, answer.status, answer.body[:300]))
        return answer.json()

    def close(self):
        if self.connection is not None:
            self.connection.close()
            self.connection = None


def all_runs(client):
    """Every run of GET /runs, following the pages."""
    runs, token = [], None
    while True:
        path = "/runs?limit=100" + ("&page_token=" + token if token else "")
        page = client.get_json(path)
        runs.extend(page["runs"])
        token = page["next_page_token"]
        if not token:
            return runs


def wait_terminal(client, ids, timeout):
    """Waits until every run of `ids` is succeeded, failed or cancelled; returns their resources."""
    deadline = time.monotonic() + timeout
    pending = set(ids)
    done = {}
    while pending:
        check(time.monotonic() < deadline,
              "runs not finished within %d s: %s" % (timeout, sorted(pending)[:5]))
        for run_id in list(pending):
            run = client.get_json("/runs/" + run_id)
            if run["status"] in TERMINAL:
                done[run_id] = run
                pending.discard(run_id)
        if pending:
            time.sleep(0.1)
    return done


def web_dir(work):
    """A one-file static folder, so the suites do not depend on the real page."""
    path = os.path.join(work, "web")
    os.makedirs(path, exist_ok=True)
    with open(os.path.join(path, "index.html"), "w") as f:
        f.write("<!doctype html><title>granular reliability page</title>\n")
    return path


def work_dir(name):
    return tempfile.mkdtemp(prefix="granular-%s." % name, dir=os.environ.get("TMPDIR", "/tmp"))


def main(run):
    """Runs a suite's `run()`, turns a Failure into exit code 1 with its message."""
    try:
        run()
    except Failure as failure:
        print("FAIL: %s" % failure, file=sys.stderr, flush=True)
        sys.exit(1)
