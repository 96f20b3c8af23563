#!/usr/bin/python3
"""Access: with a token configured (--token or GRANULAR_TOKEN), the mutating endpoints need
`Authorization: Bearer <token>` (401 + WWW-Authenticate otherwise, problem+json), reads stay
open unless the server runs with --reads token (then the GETs of runs need it too, /healthz,
/params and the page stay open), and the token appears in no answer (headers or body) and no
log line.

  access.py --server PATH/granular-server"""
import argparse
import os
import shutil

import harness
from harness import check, log

TOKEN = "s3cret-Token-of-the-access-suite"


def run():
    parser = argparse.ArgumentParser()
    parser.add_argument("--server", required=True)
    args = parser.parse_args()
    work = harness.work_dir("access")
    seen = []  # every answer's headers and body, searched for the token at the end
    tried = 0

    def call(client, method, path, body=None, headers=None):
        nonlocal tried
        tried += 1
        answer = client.request(method, path, body, headers)
        seen.append(repr(answer.headers) + answer.body.decode(errors="replace"))
        return answer

    def expect_denied(answer, what):
        check(answer.status == 401, "%s: %d, expected 401" % (what, answer.status))
        check(answer.header("WWW-Authenticate").startswith("Bearer"), what + ": WWW-Authenticate")
        check(answer.header("Content-Type").startswith("application/problem+json"),
              what + ": not problem+json")

    wrong_credentials = [
        None,
        {"Authorization": "Bearer"},
        {"Authorization": "Bearer "},
        {"Authorization": "Bearer wrong"},
        {"Authorization": "Bearer " + TOKEN[:-1]},
        {"Authorization": "Bearer " + TOKEN + "x"},
        {"Authorization": "Bearer " + TOKEN.upper()},
        {"Authorization": "Basic " + TOKEN},
        {"Authorization": TOKEN},
        {"X-Token": TOKEN},
    ]
    good = {"Authorization": "Bearer " + TOKEN}
    web = harness.web_dir(work)
    for how in ("flag", "environment", "private reads"):
        log("== token from the %s" % ("environment, --reads token" if how == "private reads"
                                       else how))
        private = how == "private reads"
        flags = ["--workers", "1"] + (["--token", TOKEN] if how == "flag" else [])
        flags += ["--reads", "token"] if private else []
        data = os.path.join(work, "data-" + how.replace(" ", "-"))
        server = harness.Server(args.server, data, web, flags,
                                env=None if how == "flag" else {"GRANULAR_TOKEN": TOKEN},
                                log_path=os.path.join(work, how.replace(" ", "-") + ".log")).start()
        try:
            client = server.client()
            for headers in wrong_credentials:
                what = "POST /runs with %s" % (headers or "no credentials")
                expect_denied(call(client, "POST", "/runs", harness.TINY_RUN, headers), what)
                # A wrong token is refused before the body is even looked at.
                expect_denied(call(client, "POST", "/runs", "{broken", headers), what + " (bad body)")
                expect_denied(call(client, "POST", "/runs?token=" + TOKEN, harness.TINY_RUN,
                                   headers), what + " (token in the query)")
            created = call(client, "POST", "/runs", harness.TINY_RUN, good)
            check(created.status == 202, "POST with the token: %d" % created.status)
            run_id = created.json()["id"]
            for headers in wrong_credentials:
                expect_denied(call(client, "POST", "/runs/%s/cancel" % run_id, None, headers),
                              "cancel with %s" % headers)
                expect_denied(call(client, "DELETE", "/runs/" + run_id, None, headers),
                              "DELETE with %s" % headers)
            reader = harness.Client("127.0.0.1", server.port, headers=good)
            done = harness.wait_terminal(reader, [run_id], 300)[run_id]
            check(done["status"] == "succeeded", "the run %s" % done["status"])
            reads = ["/runs", "/runs/" + run_id, "/runs/%s/texture" % run_id,
                     "/runs/%s/series" % run_id, "/runs/%s/network" % run_id,
                     "/runs/%s/data.h5" % run_id]
            for path in ["/healthz", "/params", "/"] + reads:
                if private and path in reads:
                    for headers in wrong_credentials:
                        expect_denied(call(client, "GET", path, None, headers),
                                      "GET %s with %s" % (path, headers))
                    answer = call(client, "GET", path, None, good)
                else:
                    answer = call(client, "GET", path)
                check(answer.status == 200, "GET %s: %d" % (path, answer.status))
            answer = call(client, "POST", "/runs/%s/cancel" % run_id, None, good)
            check(answer.status == 409, "cancel of a finished run with the token: %d" %
                  answer.status)
            answer = call(client, "DELETE", "/runs/" + run_id, None, good)
            check(answer.status == 204, "DELETE with the token: %d" % answer.status)
            check(server.stop() == 0, "the server did not stop cleanly")
        finally:
            if server.alive():
                server.kill9()
        with open(server.log_path, errors="replace") as f:
            check(TOKEN not in f.read(), "the token is in the %s log" % how)
    for text in seen:
        check(TOKEN not in text, "the token is in an answer: %s" % text[:300])
    log("access: passed; %d requests, every mutating one (and every read of runs with --reads "
        "token) without the token answered 401, the token in no answer and no log" % tried)
    shutil.rmtree(work)


if __name__ == "__main__":
    harness.main(run)
