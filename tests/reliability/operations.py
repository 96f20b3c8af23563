#!/usr/bin/python3
"""Operations: what a lab running the service for months relies on, against the real binary.

- Metrics: a real Prometheus (Debian's /usr/bin/prometheus) scrapes GET /metrics with the
  token; a PromQL query through its HTTP API sees the run counter move after a POST.
- Retention: `retain --dry-run` lists the runs --retain would delete and deletes nothing; a
  server started with --retain deletes them (a study's runs stay), and /metrics counts the
  bytes reclaimed.
- Backup under kill: `backup DIR` is killed (SIGKILL) at random moments while the server serves
  and runs; each time DIR is either absent or a complete backup. A backup taken while a run is
  running is restored into a new data folder, whose server serves the same runs and textures.
- Bad input: malformed --max-disk and --retain, and a backup to a folder that is not empty or
  not writable, give a clear error and change nothing.

  operations.py --server PATH/granular-server [--kills N]
Exit code 77: no Prometheus on this machine (scripts/setup.sh installs it)."""
import argparse
import json
import os
import random
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.parse
import urllib.request

import harness
from harness import check, log

TOKEN = "operations-suite-token"
AUTH = {"Authorization": "Bearer " + TOKEN}
PROMETHEUS = "/usr/bin/prometheus"


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def post_run(client, params, headers=AUTH):
    answer = client.request("POST", "/runs", json.dumps(params).encode(),
                            dict(headers, **{"Content-Type": "application/json"}))
    check(answer.status == 202, "POST /runs: %d %s" % (answer.status, answer.body[:200]))
    return answer.json()["id"]


def metric(text, series):
    for line in text.splitlines():
        if line.startswith(series + " "):
            return float(line[len(series) + 1:])
    return None


def prometheus_query(port, query):
    url = "http://127.0.0.1:%d/api/v1/query?%s" % (port, urllib.parse.urlencode({"query": query}))
    with urllib.request.urlopen(url, timeout=10) as answer:
        document = json.load(answer)
    check(document.get("status") == "success", "PromQL %r: %s" % (query, document))
    return document["data"]["result"]


def check_metrics(binary, work):
    data = os.path.join(work, "metrics-data")
    server = harness.Server(binary, data, harness.web_dir(work), ["--token", TOKEN]).start()
    prometheus = None
    try:
        client = server.client()
        check(client.request("GET", "/metrics").status == 401, "/metrics without the token")
        token_file = os.path.join(work, "token")
        with open(token_file, "w") as f:
            f.write(TOKEN)
        prom_port = free_port()
        config = os.path.join(work, "prometheus.yml")
        with open(config, "w") as f:
            f.write("global:\n  scrape_interval: 1s\n  evaluation_interval: 1s\n"
                    "scrape_configs:\n  - job_name: granular\n    metrics_path: /metrics\n"
                    "    authorization:\n      credentials_file: %s\n"
                    "    static_configs:\n      - targets: ['127.0.0.1:%d']\n"
                    % (token_file, server.port))
        prom_log = open(os.path.join(work, "prometheus.log"), "wb")
        prometheus = subprocess.Popen(
            [PROMETHEUS, "--config.file=" + config, "--storage.tsdb.path=" +
             os.path.join(work, "tsdb"), "--web.listen-address=127.0.0.1:%d" % prom_port],
            stdout=prom_log, stderr=prom_log, start_new_session=True)

        def scraped(query, predicate, what, timeout=60):
            deadline = time.monotonic() + timeout
            result = None
            while time.monotonic() < deadline:
                check(prometheus.poll() is None, "prometheus exited; see prometheus.log")
                try:
                    result = prometheus_query(prom_port, query)
                except OSError:
                    result = None  # not listening yet
                if result is not None and predicate(result):
                    return result
                time.sleep(0.5)
            raise harness.Failure("%s: %r gave %r" % (what, query, result))

        scraped('up{job="granular"}', lambda r: r and r[0]["value"][1] == "1",
                "Prometheus scrapes /metrics with the token")
        before = scraped('granular_runs{status="succeeded"}', lambda r: bool(r),
                         "the runs gauge is there")
        check(before[0]["value"][1] == "0", "no run succeeded yet: %r" % before)
        run_id = post_run(client, harness.TINY_RUN)
        harness.wait_terminal(client, [run_id], 120)
        moved = scraped('sum(granular_http_requests_total{route="/runs",method="POST"})',
                        lambda r: r and float(r[0]["value"][1]) >= 1,
                        "the POST is counted")
        scraped('granular_runs_finished_total{status="succeeded"}',
                lambda r: r and r[0]["value"][1] == "1", "the finished run is counted")
        scraped('granular_run_phase_seconds_count{phase="tilt"}',
                lambda r: r and r[0]["value"][1] == "1", "the run's phases are observed")
        scraped('granular_disk_bytes{kind="run_files"}',
                lambda r: r and float(r[0]["value"][1]) > 0, "the run file's bytes")
        log("metrics: Prometheus scraped /metrics with the token; PromQL saw POST /runs counted "
            "(%s) and the run finish" % moved[0]["value"][1])
    finally:
        if prometheus is not None:
            os.killpg(prometheus.pid, signal.SIGTERM)
            prometheus.wait(timeout=30)
        server.stop()


def run_cli(binary, *args, env=None):
    environment = dict(os.environ)
    environment.update(env or {})
    return subprocess.run([binary] + list(args), capture_output=True, text=True, timeout=120,
                          env=environment)


def check_retention(binary, work):
    data = os.path.join(work, "retention-data")
    web = harness.web_dir(work)
    server = harness.Server(binary, data, web).start()
    client = server.client()
    runs = [post_run(client, dict(harness.TINY_RUN, seed=seed), {}) for seed in (1, 2, 3)]
    harness.wait_terminal(client, runs, 120)
    study = client.request("POST", "/studies", json.dumps(
        {"base": harness.TINY_RUN, "vary": {"seed": [4, 5]}}).encode(),
        {"Content-Type": "application/json"})
    check(study.status == 202, "POST /studies: %d" % study.status)
    study_runs = [r["id"] for r in study.json()["runs"]]
    harness.wait_terminal(client, study_runs, 120)
    server.stop()
    files_before = sorted(os.listdir(os.path.join(data, "runs")))

    listing = run_cli(binary, "retain", "--data", data, "--retain", "1", "--dry-run")
    check(listing.returncode == 0, "retain --dry-run: %s" % listing.stderr)
    listed = [line.split()[0] for line in listing.stdout.splitlines()[1:-1]]
    check(listed == runs[:2], "dry run lists the two oldest runs outside the study: %r" % listed)
    check("2 run(s)" in listing.stdout, "dry run's total: %r" % listing.stdout)
    check(sorted(os.listdir(os.path.join(data, "runs"))) == files_before,
          "the dry run deleted nothing")

    server = harness.Server(binary, data, web, ["--retain", "1"]).start()
    client = server.client()
    for run_id in runs[:2]:
        check(client.request("GET", "/runs/" + run_id).status == 404, "%s deleted" % run_id)
    for run_id in [runs[2]] + study_runs:
        check(client.request("GET", "/runs/" + run_id + "/texture").status == 200,
              "%s kept" % run_id)
    remaining = os.listdir(os.path.join(data, "runs"))
    check(not any(name.startswith(runs[0]) or name.startswith(runs[1]) for name in remaining),
          "the deleted runs' files are gone: %r" % remaining)
    reclaimed = metric(client.request("GET", "/metrics").body.decode(),
                       "granular_reclaimed_bytes_total")
    check(reclaimed and reclaimed > 0, "reclaimed bytes counted: %r" % reclaimed)
    server.stop()
    log("retention: the dry run listed %d runs and deleted none; --retain 1 deleted them "
        "(%d bytes), kept the newest and the study's" % (len(listed), reclaimed))


def is_complete_backup(path):
    manifest = os.path.join(path, "backup.json")
    if not os.path.exists(manifest):
        return False
    with open(manifest) as f:
        document = json.load(f)
    for entry in document["files"]:
        check(os.path.getsize(os.path.join(path, entry["path"])) == entry["bytes"],
              "%s in %s has not its manifest's size" % (entry["path"], path))
    return True


def check_backup(binary, work, kills):
    data = os.path.join(work, "backup-data")
    web = harness.web_dir(work)
    server = harness.Server(binary, data, web).start()
    client = server.client()
    done = [post_run(client, dict(harness.TINY_RUN, seed=seed), {}) for seed in range(1, 9)]
    harness.wait_terminal(client, done, 300)
    textures = {run_id: client.request("GET", "/runs/" + run_id + "/texture").body
                for run_id in done}
    # A run in progress, and reads, during the backups.
    running = post_run(client, harness.SHORT_RUN, {})

    timing = os.path.join(work, "timed-backup")
    started = time.monotonic()
    timed = run_cli(binary, "backup", timing, "--data", data)
    seconds = time.monotonic() - started
    check(timed.returncode == 0, "backup: %s" % timed.stderr)
    shutil.rmtree(timing)

    complete = absent = 0
    rng = random.Random(7)
    for kill in range(kills):
        target = os.path.join(work, "backup-%d" % kill)
        process = subprocess.Popen([binary, "backup", target, "--data", data],
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        # Most kills land inside the copy; some after it, when the backup is complete.
        time.sleep(rng.uniform(0, 1.5 * seconds))
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=30)
        check(client.request("GET", "/runs/" + done[0]).status == 200, "the server serves")
        if os.path.exists(target):
            check(is_complete_backup(target), "kill %d left a partial backup at %s" % (kill,
                                                                                    target))
            complete += 1
        else:
            absent += 1
            refused = run_cli(binary, "restore", target, os.path.join(work, "never"))
            check(refused.returncode == 1 and "not a complete backup" in refused.stderr,
                  "restoring an absent backup: %r" % refused.stderr)
    check(absent > 0, "no kill landed in the middle of a backup (%d complete)" % complete)

    final = os.path.join(work, "backup-final")
    taken = run_cli(binary, "backup", final, "--data", data)
    check(taken.returncode == 0, "backup while running: %s" % taken.stderr)
    harness.wait_terminal(client, [running], 120)
    server.stop()

    restored = os.path.join(work, "restored-data")
    answer = run_cli(binary, "restore", final, restored)
    check(answer.returncode == 0, "restore: %s" % answer.stderr)
    again = harness.Server(binary, restored, web).start()
    client = again.client()
    for run_id, texture in textures.items():
        served = client.request("GET", "/runs/" + run_id + "/texture")
        check(served.status == 200 and served.body == texture,
              "the restored %s serves its texture" % run_id)
    # The run that was running when the backup was taken is queued again there.
    harness.wait_terminal(client, [running], 120)
    again.stop()
    log("backup: %.2f s for %d runs; %d kills: %d left no folder, %d a complete backup; the "
        "restored folder serves the %d textures" % (seconds, len(done), kills, absent, complete,
                                                   len(textures)))


def check_bad_input(binary, work):
    nowhere = os.path.join(work, "never-created")
    for flag, value in (("--max-disk", "lots"), ("--max-disk", "0"), ("--max-disk", "5Q"),
                        ("--retain", "-3"), ("--retain", "30days"), ("--retain", "0d")):
        answer = run_cli(binary, "--data", nowhere, "--port", "0", flag, value)
        check(answer.returncode == 2 and flag in answer.stderr,
              "%s %s: exit %d, %r" % (flag, value, answer.returncode, answer.stderr[:200]))
        check(not os.path.exists(nowhere), "%s %s created the data folder" % (flag, value))
    data = os.path.join(work, "bad-data")
    server = harness.Server(binary, data, harness.web_dir(work)).start()
    server.stop()
    full = os.path.join(work, "not-empty")
    os.makedirs(full)
    with open(os.path.join(full, "keep.txt"), "w") as f:
        f.write("mine")
    answer = run_cli(binary, "backup", full, "--data", data)
    check(answer.returncode == 1 and "not empty" in answer.stderr, "backup to a full folder: %r"
          % answer.stderr)
    check(os.listdir(full) == ["keep.txt"], "the full folder was changed")
    a_file = os.path.join(work, "a-file")
    with open(a_file, "w") as f:
        f.write("not a folder")
    answer = run_cli(binary, "backup", os.path.join(a_file, "backup"), "--data", data)
    check(answer.returncode == 1 and "cannot write" in answer.stderr,
          "backup to an unwritable place: %r" % answer.stderr)
    answer = run_cli(binary, "backup", os.path.join(work, "b"), "--data", nowhere)
    check(answer.returncode == 1 and "holds no runs.sqlite3" in answer.stderr,
          "backup of no data folder: %r" % answer.stderr)
    check(not os.path.exists(os.path.join(work, "b")), "a failed backup left its folder")
    log("bad input: --max-disk and --retain refused, backups to a full or unwritable folder "
        "refused, nothing changed")


def run():
    parser = argparse.ArgumentParser()
    parser.add_argument("--server", required=True)
    parser.add_argument("--kills", type=int, default=12)
    args = parser.parse_args()
    work = harness.work_dir("operations")
    check_bad_input(args.server, work)
    check_retention(args.server, work)
    check_backup(args.server, work, args.kills)
    if not os.access(PROMETHEUS, os.X_OK):
        print("SKIP: metrics: no %s (scripts/setup.sh installs Debian's prometheus)"
              % PROMETHEUS, flush=True)
        shutil.rmtree(work, ignore_errors=True)
        sys.exit(77)
    check_metrics(args.server, work)
    shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    harness.main(run)
