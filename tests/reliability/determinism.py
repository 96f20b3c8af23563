#!/usr/bin/python3
"""Determinism: the same parameters and seed, submitted twice to a server with one worker,
give byte-identical texture documents; so does a third submission on a server with a fresh
data directory (its own rain, no cached bed), for the default solver and for a shuffled
sweep order at another friction.

  determinism.py --server PATH/granular-server"""
import argparse
import os
import shutil

import harness
from harness import check, log

CASES = [
    dict(harness.TINY_RUN, name="ordered"),
    dict(harness.TINY_RUN, name="shuffled", friction=0.3, sweep_order="shuffled", seed=5),
]


def textures(binary, work, label):
    """Each case twice on one server (the second from the cached bed): their documents."""
    server = harness.Server(binary, os.path.join(work, label), harness.web_dir(work),
                            ["--workers", "1"], log_path=os.path.join(work, label + ".log"))
    server.start()
    try:
        client = server.client()
        ids = []
        for case in CASES + CASES:
            answer = client.request("POST", "/runs", case)
            check(answer.status == 202, "POST: %d" % answer.status)
            ids.append(answer.json()["id"])
        for run_id, run in harness.wait_terminal(client, ids, 600).items():
            check(run["status"] == "succeeded", "run %s: %s" % (run_id, run["status"]))
        documents = []
        for run_id in ids:
            answer = client.request("GET", "/runs/%s/texture" % run_id)
            check(answer.status == 200, "texture: %d" % answer.status)
            documents.append(answer.body)
        check(server.stop() == 0, "the server did not stop cleanly")
        return documents
    finally:
        if server.alive():
            server.kill9()


def run():
    parser = argparse.ArgumentParser()
    parser.add_argument("--server", required=True)
    args = parser.parse_args()
    work = harness.work_dir("determinism")
    first = textures(args.server, work, "first")
    second = textures(args.server, work, "second")
    for index, case in enumerate(CASES):
        copies = [first[index], first[index + len(CASES)], second[index]]
        check(all(c == copies[0] for c in copies),
              "case %s: the texture documents differ" % case["name"])
        log("   %-8s 3 runs, identical texture documents (%d bytes)" %
            (case["name"], len(copies[0])))
    check(first[0] != first[1], "two different cases gave the same document")
    log("determinism: passed")
    shutil.rmtree(work)


if __name__ == "__main__":
    harness.main(run)
