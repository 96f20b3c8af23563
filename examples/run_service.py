#!/usr/bin/env python3
"""Launch one tilt experiment on a granular-server, wait for it, download its results.

  run_service.py --grains 400 --width 20 --out run-400
  run_service.py params.json --set friction=0.3 --server http://simhost:8080 --out mu03

Queues a run (POST /runs, with an Idempotency-Key so that a retry after a dropped connection
makes no second run), shows its progress on the terminal, and once it has succeeded saves
into the output directory:

  run.json      the run resource (GET /runs/{id}): parameters, result, timings
  texture.json  the texture document (GET /runs/{id}/texture, SPEC section 4)
  data.h5       the run's HDF5 file (GET /runs/{id}/data.h5, SPEC section 5)

Exit status: 0 succeeded and downloaded; 1 the run failed or was cancelled, or the server
refused a request (its problem detail is printed); 2 bad command line; 130 Ctrl-C while
waiting (the run goes on on the server: --attach RUN_ID waits for it again).
"""

import argparse
import json
import os
import sys
import time
import uuid
from pathlib import Path

import requests

# Parameters with an option of their own (every other one: --set NAME=VALUE). Defaults are
# the server's (the paper's values, GET /params), so an option left out is not sent.
OPTIONS = {"name": str, "seed": int, "grains": int, "width": float, "friction": float,
           "tilt_rate": float, "time_step": float, "theta_max": float, "window": float}


class Refused(Exception):
    """The server answered with an error; the message is its problem detail."""


def problem(response):
    """The RFC 9457 problem detail of an error response, with its field errors."""
    try:
        body = response.json()
    except ValueError:
        return f"HTTP {response.status_code}: {response.text[:300]}"
    text = f"HTTP {response.status_code} {body.get('title', '')}: {body.get('detail', '')}"
    for error in body.get("errors") or []:
        line = f"{error.get('field') or '(body)'}: {error.get('message')}"
        if line not in text:  # the detail often says it already
            text += "\n  " + line
    return text


class Service:
    def __init__(self, url, token, timeout):
        self.url = url.rstrip("/")
        self.session = requests.Session()
        if token:  # POST and DELETE need it with --token; GETs too with --reads token
            self.session.headers["Authorization"] = f"Bearer {token}"
        self.timeout = timeout

    def request(self, method, path, retries=3, **kwargs):
        """One request; a dropped connection and 429/503 (queue full) are retried."""
        for attempt in range(retries + 1):
            try:
                response = self.session.request(method, self.url + path, timeout=self.timeout,
                                                **kwargs)
            except (requests.ConnectionError, requests.Timeout) as error:
                if attempt == retries:
                    raise Refused(f"{method} {self.url}{path}: no answer after {retries + 1} "
                                  f"tries ({type(error).__name__})") from None
                time.sleep(2 ** attempt)
                continue
            if response.status_code in (429, 503) and attempt < retries:
                time.sleep(float(response.headers.get("Retry-After", 2 ** attempt)))
                continue
            if response.status_code >= 400:
                raise Refused(f"{method} {path}: {problem(response)}")
            return response
        raise AssertionError("unreachable")

    def launch(self, params, key):
        # The same key and body sent again (this loop's retries, or the user's second try
        # with --key) answers with the run the first request made, never a second one.
        response = self.request("POST", "/runs", json=params, headers={"Idempotency-Key": key})
        return response.json()

    def run(self, run_id):
        return self.request("GET", f"/runs/{run_id}").json()

    def download(self, path, target):
        """Streams a file to target (via a temporary name: no half file on an interruption)."""
        partial = target.with_name(target.name + ".partial")
        with self.request("GET", path, stream=True) as response, open(partial, "wb") as out:
            for chunk in response.iter_content(chunk_size=1 << 20):
                out.write(chunk)
        partial.replace(target)


class Progress:
    """One line redrawn in place on a terminal; a line per phase or tenth when piped."""

    def __init__(self, stream=sys.stderr):
        self.stream, self.tty, self.last = stream, stream.isatty(), None
        self.drawn = False

    def show(self, run):
        p = run.get("progress") or {}
        fraction = float(p.get("fraction") or 0.0)
        phase = p.get("phase") or run["status"]  # null phase: queued, not started
        bar = "#" * int(30 * fraction)
        line = (f"{run['id']} [{bar:<30}] {100 * fraction:5.1f}% {phase:<7}"
                f" theta {float(p.get('theta') or 0.0):6.2f} deg")
        if self.tty:
            self.stream.write("\r" + line)
            self.drawn = True
        elif (phase, int(10 * fraction)) != self.last:
            self.stream.write(line + "\n")
            self.last = (phase, int(10 * fraction))
        self.stream.flush()

    def end(self):
        if self.drawn:  # leave the last state on its line
            self.stream.write("\n")
            self.drawn = False


def wait(service, run_id, poll, progress):
    while True:
        run = service.run(run_id)
        progress.show(run)
        if run["status"] in ("succeeded", "failed", "cancelled"):
            progress.end()
            return run
        time.sleep(poll)


def parameters(args, parser):
    """The POST body: the JSON file, then the options, then --set (the last one wins)."""
    params = {}
    if args.params:
        try:
            params = json.loads(args.params.read_text())
        except (OSError, ValueError) as error:
            parser.error(f"{args.params}: {error}")
        if not isinstance(params, dict):
            parser.error(f"{args.params}: not a JSON object of run parameters")
    for name in OPTIONS:
        value = getattr(args, name)
        if value is not None:
            params[name] = value
    for item in args.set:
        name, sep, value = item.partition("=")
        if not sep:
            parser.error(f"--set {item}: expected NAME=VALUE")
        try:  # JSON first (numbers, true, "text"); a bare word is a string
            params[name] = json.loads(value)
        except ValueError:
            params[name] = value
    return params


def main():
    parser = argparse.ArgumentParser(
        description="Launch a tilt experiment on a granular-server, show its progress, and "
                    "download its texture document and HDF5 file.",
        epilog="Parameters left out take the server's defaults (the paper's values; GET "
               "/params lists them). Exit status: 0 done, 1 the run failed or was cancelled "
               "or a request was refused, 2 bad command line, 130 interrupted while waiting "
               "(the run goes on; --attach ID waits again).")
    parser.add_argument("params", nargs="?", type=Path,
                        help="JSON file of run parameters (the body of POST /runs)")
    for name, kind in OPTIONS.items():
        parser.add_argument("--" + name.replace("_", "-"), dest=name, type=kind,
                            metavar={str: "TEXT", int: "N", float: "X"}[kind],
                            help=f"run parameter {name}")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="any other run parameter (repeatable; VALUE is JSON or text)")
    parser.add_argument("--server", metavar="URL", default=os.environ.get("GRANULAR_URL",
                                                           "http://127.0.0.1:8080"),
                        help="the server's URL (default $GRANULAR_URL or %(default)s)")
    parser.add_argument("--token", metavar="TOKEN", default=os.environ.get("GRANULAR_TOKEN"),
                        help="bearer token of a server started with --token (default "
                             "$GRANULAR_TOKEN; the variable keeps it out of the process list)")
    parser.add_argument("--key", help="Idempotency-Key (default: a new UUID, printed; give it "
                                      "again to retry the same launch without a second run)")
    parser.add_argument("--attach", metavar="RUN_ID",
                        help="wait for and download an existing run instead of launching one")
    parser.add_argument("--out", type=Path, metavar="DIR",
                        help="output directory (default run-<id>)")
    parser.add_argument("--poll", type=float, default=1.0, metavar="SECONDS",
                        help="between two looks at the run (default %(default)s)")
    parser.add_argument("--timeout", type=float, default=60.0, metavar="SECONDS",
                        help="seconds one HTTP request may take (default %(default)s)")
    args = parser.parse_args()

    params = None if args.attach else parameters(args, parser)
    service = Service(args.server, args.token, args.timeout)
    progress = Progress()
    try:
        if args.attach:
            run_id = args.attach
        else:
            key = args.key or str(uuid.uuid4())
            run = service.launch(params, key)
            run_id = run["id"]
            print(f"run {run_id} {run['status']} (Idempotency-Key {key})", file=sys.stderr)
        try:
            run = wait(service, run_id, args.poll, progress)
        except KeyboardInterrupt:
            progress.end()
            print(f"stopped waiting; the run goes on: {sys.argv[0]} --attach {run_id} "
                  f"--server {service.url}", file=sys.stderr)
            return 130
        if run["status"] != "succeeded":  # failed (with the server's error) or cancelled
            reason = f": {run['error']}" if run.get("error") else ""
            print(f"run {run_id} {run['status']}{reason}", file=sys.stderr)
            return 1
        out = args.out or Path(f"run-{run_id}")
        out.mkdir(parents=True, exist_ok=True)
        (out / "run.json").write_text(json.dumps(run, indent=2) + "\n")
        service.download(f"/runs/{run_id}/texture", out / "texture.json")
        service.download(f"/runs/{run_id}/data.h5", out / "data.h5")
    except Refused as error:
        progress.end()
        print(f"run_service.py: {error}", file=sys.stderr)
        return 1
    result = run["result"] or {}
    theta_c = result.get("theta_c")
    print(f"run {run_id} succeeded: theta_c = "
          f"{'none (no avalanche)' if theta_c is None else f'{theta_c:.3f} deg'}, "
          f"{result.get('contacts')} contacts in {result.get('snapshots')} snapshots, "
          f"{result.get('wall_seconds', 0):.1f} s", file=sys.stderr)
    print(out)  # stdout: the directory, for scripts (dir=$(run_service.py ...))
    return 0


if __name__ == "__main__":
    sys.exit(main())
