#!/usr/bin/python3
"""Bad input: thousands of malformed or hostile requests over raw sockets, every one invalid, so
every answer must be a 4xx problem document (RFC 9457) or, where a limit applies, a closed
connection. Never a 5xx, a 2xx/3xx, a crash or a hang; the server's memory stays bounded, no
run is created, and a normal run still succeeds afterwards.

    bad_input.py --server PATH/granular-server [--count N] [--seed S] [--threads T]
                 [--only INDEX] [--way both|open|half-closed] [--valid N]
                 [--rss-growth-mib M] [--malloc-arena-max N] [--verbose]

Defaults: 10,000 requests, seed 1, 6 threads (about 20 s in a release build, 10 s of which
are the read timeouts of the slow cases). Each exchange is generated from
random.Random("seed:x:index") alone, so a failure is replayed with --seed S --only INDEX
(a slow one, category length_lie_short, with --only-slow INDEX).
85 % of the exchanges are one request on a fresh connection, 7 % are 2..8 requests sent one
after the other on a kept-alive connection (each judged), 8 % are 2..8 requests pipelined in
one write: httplib 0.11 reads up to 4 KiB ahead into a buffer it drops after each request,
so only the first answer is judged against its request; the others that come back must
still be 4xx problems, and the requests lost are counted ("left unanswered by httplib").

Two ways of sending (issue 13): the even exchange indices keep the write side open until the
answer is in, as before; the odd ones are half-closed: the client shuts down its write side
(shutdown(SHUT_WR), a FIN) once its request is written, as `nc -N` and HTTP/1.0 scripts do
(sendall, shutdown, read). A kept-alive sequence half-closes after its last request, a
pipeline after its one write; the slow cases alternate too (half-closed, the server sees the
end of the request at once instead of waiting until its read timeout). The bytes sent are the
same either way, so --only INDEX replays an exchange its way; --way open or half-closed sends
every exchange one way. The ways run one after the other, each its half of --count, and the
runs are listed after each (none may appear). Then --valid (50) valid tiny POST /runs, in three
framings (HTTP/1.1, with Connection: close, HTTP/1.0), and as many valid GETs, each on a fresh
connection, are sent each way: every one must be answered (202, 200), and the runs that appear
must be exactly those of the 202s (they are cancelled afterwards). The suite prints a Markdown
table of both ways: requests sent, answered, closed by a limit, left by httplib in pipelines,
without an answer (failures), runs without their 202. httplib 0.11 dropped most answers to a
half-closed client (it took the FIN for a dead peer just before writing; 592 of 600 raw GET
and POST /runs went unanswered), and each POST /runs among them queued a run its client never
learned of; the server now serves its connections through a stream of its own
(server/src/http/http_server.cpp). Against the old server this suite fails at once: 54 of
the first 164 half-closed requests had no answer, and 50 of 50 valid half-closed POST /runs
made a run without a 202.

An answer is accepted when its status is 400..499, its Content-Type is
application/problem+json, and its body is a JSON object whose "status" is the HTTP status and
whose "title" is a non-empty string (a 405 also carries Allow; a 422 of a field-level mistake
names the field). A connection closed (or reset) by the server without an answer is accepted
("closed by a limit") only in the categories where a limit of the server or of httplib applies:

  category           what it sends                                      closed ok?
  json_broken        truncated/mutated run bodies, random bytes, bad UTF-8   no
  json_nesting       '[' / '{"a":' nested up to the body limit (65,000)       no
  wrong_type         each field of GET /params with values of other types     no
  bad_number         NaN, Infinity, 1e999, -0 where 0 is out of range, huge   no
                     integers, values just outside the bounds
  unknown_field      unknown keys (near-misses, unicode, empty key)           no
  huge_string        names/keys up to the body limit, control characters      no
  duplicate_key      the same key 2..1000 times, every value invalid          no
  content_type       refused media types with a valid body; missing or        no
                     form types with an invalid one
  bad_query          /runs?limit|page_token|status, /series?every, ?theta     no
  bad_id             non-hex, long, traversal, %FF, %00 run ids on each route no
  traversal          /../, ..%2f, %2e%2e, %252e, backslashes, %00, long       no
                     paths, absolute URIs, aimed at /etc/passwd and at the
                     server's own SQLite file (a sibling of the web folder)
  bad_method         FOO, get, TRACE, CONNECT, PROPFIND, PRI (h2 preface)...  no
  bad_version        HTTP/0.9 lines, HTTP/2.0, HTTP/1.2, lower case...       no
  wrong_method       PUT/PATCH/DELETE/POST/OPTIONS on the known paths         no
  header_injection   bare CR/LF, NUL, obs-fold, lines without a colon         no
                     (on an otherwise invalid request, see below)
  bad_range          garbage and valid Range headers on error responses       no
  expect_continue    Expect: 100-continue with oversized/chunked/invalid      yes (oversized)
  oversized          Content-Length above the limit (with or without the      yes
                     body, up to 10^30), 10^5 and 10^6 '[' bodies
  chunked            Transfer-Encoding chunked/ChUnKeD/gzip/identity, with    yes
                     and without a Content-Length
  huge_headers       one header beyond httplib's 8 KiB line limit, thousands  yes
                     of headers
  garbage_line       random bytes, TLS ClientHello, request lines > 8 KiB     yes
  length_lie_long    a Content-Length shorter than the body sent              yes
  length_lie_short   a Content-Length longer than the body sent, unfinished   yes (slow)
                     headers, a line without its newline: the server answers
                     or closes at its 10 s read timeout. Only a few, all at
                     once in their own threads, so the suite stays fast.

Known leniencies of httplib 0.11 (not fixable in the server without patching httplib, which
Debian ships compiled), so these requests are made invalid by other means too (an unknown
path, an invalid body) and the check is that the malformed part does no harm:
- a header line without a colon, an obs-fold line, or one cut by a bare CR is dropped rather
  than refused with 400, and a bare LF ends a header line;
- a header with an empty value is dropped: "Content-Type:" is no Content-Type (taken, as from
  curl -d), "Content-Length:" is no length (a POST without one has no body: for /runs, the
  paper's run), so neither is sent with an otherwise valid request;
- the request line is split on any whitespace ("GET\t/\tHTTP/1.1" is served, as RFC 9112
  section 3 allows), so those lines name an unknown path.
A 1xx interim answer (100 Continue) is skipped. Answers observed: every request of every
category is answered with a 4xx problem except the slow ones, of which a line without its
newline is closed at the read timeout without an answer. Half-closed, every slow case is
answered 400 at once: the server sees the end of the request.

Memory: VmRSS is sampled after 10 % of the exchanges (every category has been served by then)
and at the end; it may grow by at most --rss-growth-mib (64 MiB). The server runs with
MALLOC_ARENA_MAX=2 (--malloc-arena-max): with glibc's default of 8 arenas per core the 48 HTTP
threads spread over many arenas, each keeping freed pieces of the largest requests (1 MiB
header lines), 30-50 MiB more here, converging, and more on a machine with more cores; that is
no leak, but it would make any bound depend on the machine. Thread stacks stay: libstdc++'s
std::regex recurses once per character, and a thread's stack, once touched, stays resident;
httplib matches a Range header with one (about 0.5 KiB of stack per byte: 4 MiB for an 8 KiB
header, up to 48 x 4 MiB in all; httplib's, not fixable in the server), so the Range headers
here stay under 512 bytes; the server's routes match paths of at most 512 bytes (longer: 414).
Measured so (2 cores): +5..10 MiB after the warm-up over seeds 1..8 of 10,000 requests, and
flat (28 MiB +- 1) over 20,000 with one arena. The 64 MiB bound is well above that noise and
is exceeded by a leak of 7 KiB per request over the 9,000 after the warm-up (requests average
19 KiB, median 120 bytes); a larger --count resolves smaller leaks. Under ASan the bound is not
checked (its quarantine holds freed memory); the figures are printed.

Server bugs this suite found, fixed with it: GET /%FF terminated the server (a problem quoting
invalid UTF-8 threw from httplib's error handler; 500 elsewhere); {"grains": 1e999} was a 500;
a body with a NUL byte after the JSON was accepted; "Transfer-Encoding: identity" without a
length queued the paper's run; several Content-Length headers were taken as the first;
/index.html%00.js served index.html as a script; Range headers cut or wrapped error documents
and cut 200 answers; paths of 8 KiB took 4.7 MB of stack per HTTP thread (now 414 above 512).
"""
import argparse
import collections
import json
import math
import os
import random
import re
import select
import socket
import sys
import threading
import time
import urllib.parse

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import harness  # noqa: E402
from harness import check, log  # noqa: E402

TIMEOUT = 15.0  # seconds without an answer = a hang (the server's read timeout is 10 s)
SLOW_LIMIT = 13.0  # a slow case must be answered or closed by then
HOST = b"127.0.0.1"


class Case:
    """One request: its bytes and what its answer may be."""

    def __init__(self, category, data, closed_ok=False, expect=None, field=None, head=False,
                 pipeline_ok=False, forbid=(), note=""):
        self.category = category
        self.data = data
        self.closed_ok = closed_ok
        self.expect = expect  # a set of statuses, or None for any 4xx
        self.field = field  # a field the 422's errors must name
        self.head = head  # a HEAD request: the answer has no body
        self.pipeline_ok = pipeline_ok  # fully framed, consumed whole: safe to pipeline
        self.forbid = forbid  # byte strings the answer must not contain
        self.note = note


# --- building requests ----------------------------------------------------------------------

def request(method, target, headers=(), body=None, version=b"HTTP/1.1", host=True,
            length=True, close=None):
    """The bytes of one request. `headers` is a list of (name, value) or raw lines (bytes)."""
    method = method if isinstance(method, bytes) else method.encode()
    target = target if isinstance(target, bytes) else target.encode()
    lines = [method + b" " + target + b" " + version]
    if host:
        lines.append(b"Host: " + HOST)
    for header in headers:
        if isinstance(header, tuple):
            name, value = header
            name = name if isinstance(name, bytes) else name.encode()
            value = value if isinstance(value, bytes) else value.encode()
            lines.append(name + b": " + value)
        else:
            lines.append(header)
    if body is not None and length:
        lines.append(b"Content-Length: %d" % len(body))
    if close:
        lines.append(b"Connection: close")
    return b"\r\n".join(lines) + b"\r\n\r\n" + (body or b"")


def post_runs(body, content_type=b"application/json", headers=(), close=None):
    extra = [(b"Content-Type", content_type)] if content_type is not None else []
    return request("POST", "/runs", extra + list(headers), body, close=close)


def dumps(value):
    return json.dumps(value, ensure_ascii=False, allow_nan=True).encode("utf-8", "surrogatepass")


class Schema:
    """The run parameters from GET /params: names, types, bounds."""

    def __init__(self, params):
        self.defaults = params["defaults"]
        self.properties = params["schema"]["properties"]
        self.names = sorted(self.properties)

    def kind(self, name):
        prop = self.properties[name]
        if "enum" in prop:
            return "enum"
        return prop["type"]  # string, integer, number

    def bounds(self, name):
        prop = self.properties[name]
        low = prop.get("minimum", prop.get("exclusiveMinimum"))
        high = prop.get("maximum", prop.get("exclusiveMaximum"))
        return low, "exclusiveMinimum" in prop, high, "exclusiveMaximum" in prop

    def valid_value(self, rng, name):
        """A value the server takes for this field on its own (cross-field bounds aside)."""
        kind = self.kind(name)
        if kind == "enum":
            return rng.choice(self.properties[name]["enum"])
        if kind == "string":
            if "pattern" in self.properties[name]:
                return ""  # "bed": empty (a rain) is the one id every server takes
            return rng.choice(["", "a run", "mu = 0.3, ξ", "x" * 200])
        return self.defaults[name]

    def field_invalid(self, name, value):
        """True when the server must reject this value of this field (whatever the others)."""
        if value is None:
            return False
        kind = self.kind(name)
        if kind == "enum":
            return value not in self.properties[name]["enum"]
        if kind == "string":
            if not isinstance(value, str):
                return True
            if any(0xD800 <= ord(c) <= 0xDFFF for c in value):
                return True  # not UTF-8: the parser refuses it
            if any(ord(c) < 0x20 or ord(c) == 0x7F or 0x80 <= ord(c) <= 0x9F for c in value):
                return True
            pattern = self.properties[name].get("pattern")
            if pattern is not None:
                # A well-formed bed id that was never uploaded is refused as well.
                return value != ""
            return len(value) > self.properties[name].get("maxLength", 10 ** 9)
        if type(value) is int:
            number = value
        elif type(value) is float:
            if not math.isfinite(value):
                return True
            if kind == "integer" and not value.is_integer():
                return True
            number = value
        else:
            return True  # bool, str, list, dict
        low, low_open, high, high_open = self.bounds(name)
        if low is not None and (number <= low if low_open else number < low):
            return True
        if high is not None and (number >= high if high_open else number > high):
            return True
        return False

    def document_invalid(self, document):
        """True when the server must reject this parsed body (static checks only)."""
        if not isinstance(document, dict):
            return True
        for key, value in document.items():
            if key not in self.properties:
                return True
            if self.field_invalid(key, value):
                return True
        return False


def _no_constants(text):
    raise ValueError("constant " + text)


def body_invalid(schema, body):
    """True when `body` (bytes) is certainly refused: not JSON, or JSON the server refuses.
    A blank body means the defaults (the paper's run!), so it is never 'invalid'."""
    if body.strip(b" \t\r\n\f\v") == b"":
        return False
    text = body[3:] if body.startswith(b"\xef\xbb\xbf") else body  # nlohmann skips a BOM
    try:
        decoded = text.decode("utf-8")
    except UnicodeDecodeError:
        return True
    if decoded.strip(" \t\r\n") == "":
        return False
    try:
        document = json.loads(decoded, parse_constant=_no_constants)
    except (ValueError, RecursionError):
        return True
    return schema.document_invalid(document)


# --- the categories -------------------------------------------------------------------------

class Generator:
    def __init__(self, schema, limit, run_id):
        self.schema = schema
        self.limit = limit
        self.run_id = run_id  # a well-formed id that names no run
        self.categories = [
            ("json_broken", 12, self.json_broken),
            ("json_nesting", 4, self.json_nesting),
            ("wrong_type", 8, self.wrong_type),
            ("bad_number", 6, self.bad_number),
            ("unknown_field", 4, self.unknown_field),
            ("huge_string", 3, self.huge_string),
            ("duplicate_key", 3, self.duplicate_key),
            ("content_type", 4, self.content_type),
            ("bad_query", 7, self.bad_query),
            ("bad_id", 6, self.bad_id),
            ("traversal", 8, self.traversal),
            ("bad_method", 4, self.bad_method),
            ("bad_version", 3, self.bad_version),
            ("wrong_method", 5, self.wrong_method),
            ("header_injection", 4, self.header_injection),
            ("bad_range", 2, self.bad_range),
            ("expect_continue", 3, self.expect_continue),
            ("oversized", 4, self.oversized),
            ("chunked", 4, self.chunked),
            ("huge_headers", 3, self.huge_headers),
            ("garbage_line", 4, self.garbage_line),
            ("length_lie_long", 3, self.length_lie_long),
        ]
        self.weights = [w for _, w, _ in self.categories]

    def one(self, rng, category=None):
        if category is None:
            _, _, make = rng.choices(self.categories, self.weights)[0]
        else:
            make = next(m for name, _, m in self.categories if name == category)
        return make(rng)

    def pipelinable(self, rng):
        """A case that is fully framed and consumed whole (for pipelines and kept-alive)."""
        for _ in range(100):
            case = self.one(rng)
            if case.pipeline_ok:
                return case
        return self.wrong_type(rng)

    # Fields whose valid values keep a run tiny and need no cross-field bound.
    SAFE_FIELDS = ("name", "seed", "friction", "preparation_friction", "sweep_order",
                   "series_every", "settle_energy", "settle_time", "onset_energy",
                   "onset_flow_energy", "onset_persistence_time", "onset_run_past_time")

    def valid_body(self, rng):
        """A valid tiny run: mutated before it is sent, or sent with a refused media type."""
        document = dict(harness.TINY_RUN)
        safe = [n for n in self.SAFE_FIELDS if n in self.schema.properties]
        for name in rng.sample(safe, rng.randint(0, min(5, len(safe)))):
            document[name] = self.schema.valid_value(rng, name)
        return dumps(document)

    def invalid_body(self, rng):
        """Any body the server refuses (400 or 422)."""
        for _ in range(100):
            choice = rng.random()
            if choice < 0.4:
                body = self.mutate(rng, self.valid_body(rng))
            elif choice < 0.7:
                name = rng.choice(self.schema.names)
                body = dumps({name: self.wrong_value(rng, name)})
            else:
                body = rng.choice([b"[]", b"{", b"null", b"42", b'"x"', b'{"grains": 1}',
                                   b'{"nope": 1}', b"\xff\xfe", b"{}}", b"tru"])
            if body_invalid(self.schema, body):
                return body
        return b"{"

    def mutate(self, rng, body):
        data = bytearray(body)
        for _ in range(rng.randint(1, 4)):
            op = rng.randrange(9)
            pos = rng.randrange(len(data) + 1)
            if op == 0 and data:  # truncate
                del data[pos:]
            elif op == 1 and data:  # flip a byte
                i = rng.randrange(len(data))
                data[i] ^= 1 << rng.randrange(8)
            elif op == 2:  # insert a structural or random byte
                data[pos:pos] = bytes([rng.choice(b'{}[]",:\\ 0-.eE\x00\x7f\xff')])
            elif op == 3 and data:  # delete a run
                del data[pos:pos + rng.randint(1, 8)]
            elif op == 4:  # invalid UTF-8 (lone continuation, overlong, surrogate, 0xF5+)
                data[pos:pos] = rng.choice([b"\x80", b"\xc0\xaf", b"\xed\xa0\x80", b"\xf5\x80",
                                            b"\xe2\x82", b"\xfe", b"\xc3"])
            elif op == 5:  # random bytes
                data[pos:pos] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 16)))
            elif op == 6 and data:  # duplicate a slice
                j = rng.randrange(len(data))
                data[pos:pos] = data[j:j + rng.randint(1, 20)]
            elif op == 7:  # a literal the grammar has not
                data[pos:pos] = rng.choice([b"NaN", b"Infinity", b"-Infinity", b"undefined",
                                            b"'x'", b"0x10", b"01", b"+1", b".5", b"1.",
                                            b"/*c*/", b"//c\n", b"\\u0000"])
            elif op == 8 and data:  # swap two bytes
                i, j = rng.randrange(len(data)), rng.randrange(len(data))
                data[i], data[j] = data[j], data[i]
        return bytes(data)

    def wrong_value(self, rng, name):
        """A value of the wrong JSON type for this field (never one it takes)."""
        for _ in range(100):
            value = self._wrong_value(rng, name)
            if self.schema.field_invalid(name, value):
                return value
        return [name]

    def _wrong_value(self, rng, name):
        kind = self.schema.kind(name)
        pool = [True, False, [], [1], {}, {"a": 1}, "", "150", "NaN", [None], {"": None}]
        if kind in ("string", "enum"):
            pool += [0, 1, -1, 1.5, 1e308]
        if kind == "enum":
            pool += ["ORDERED", "random", " ordered", "ordered\u0000", "shuffled "]
        if kind == "integer":
            pool += [1.5, 150.25, 1e-9 + 20]
        return rng.choice(pool)

    def json_broken(self, rng):
        for _ in range(200):
            choice = rng.random()
            if choice < 0.6:
                body = self.mutate(rng, self.valid_body(rng))
            elif choice < 0.75:
                body = bytes(rng.randrange(256) for _ in range(rng.randint(1, 400)))
            elif choice < 0.9:  # invalid UTF-8 inside a string value or key
                bad = rng.choice([b"\xff", b"\xc0\x80", b"\xed\xbf\xbf", b"\xf4\x90\x80\x80",
                                  b"\xe0\x80\xaf", b"\x80\x80", b"\xc3("])
                if rng.random() < 0.5:
                    body = b'{"name": "ab' + bad + b'cd", "grains": 150, "width": 10}'
                else:
                    body = b'{"gr' + bad + b'ains": 150}'
            else:
                valid = self.valid_body(rng)
                body = valid[:rng.randrange(1, len(valid))]  # a clean truncation
            if body_invalid(self.schema, body):
                return Case("json_broken", post_runs(body, close=rng.random() < 0.5),
                            expect={400, 422}, pipeline_ok=True)
        raise AssertionError("json_broken: no invalid mutation found")

    def json_nesting(self, rng):
        room = self.limit - 64
        depth = rng.choice([100, 1000, 10 ** 4, 30000, rng.randint(1, room // 2)])
        depth = min(depth, room // 2)
        shape = rng.randrange(6)
        if shape == 0:
            body = b"[" * min(room, depth * 2)  # unbalanced, as deep as the limit allows
        elif shape == 1:
            body = b"[" * depth + b"]" * depth
        elif shape == 2:
            depth = min(depth, room // 6)
            body = b'{"a":' * depth + b"1" + b"}" * depth
        elif shape == 3:
            body = b'{"name": ' + b"[" * depth + b"]" * depth + b"}"
        elif shape == 4:
            depth = min(depth, room // 6)
            body = b'{"grains": ' + b'{"a":' * depth + b"1" + b"}" * depth + b"}"
        else:  # '{' without a key, deep down
            body = b'{"x": ' + b"[{" * (depth // 2)
        return Case("json_nesting", post_runs(body), expect={400, 422}, pipeline_ok=True)

    def wrong_type(self, rng):
        name = rng.choice(self.schema.names)
        document = {name: self.wrong_value(rng, name)}
        if rng.random() < 0.5:
            document.update(harness.TINY_RUN)
            document[name] = self.wrong_value(rng, name)
        return Case("wrong_type", post_runs(dumps(document)), expect={422}, field=name,
                    pipeline_ok=True)

    def bad_number(self, rng):
        numeric = [n for n in self.schema.names if self.schema.kind(n) in ("integer", "number")]
        name = rng.choice(numeric)
        low, low_open, high, high_open = self.schema.bounds(name)
        literal = rng.choice(["NaN", "Infinity", "-Infinity", "nan", "inf", "1e999", "-1e999",
                              "1" + "0" * 400, "-" + "9" * 400, "1e-99999", "0x1F", None])
        if literal is not None:
            text = literal.encode()
            # 1e-99999 is 0 (underflow), "1000...0" overflows: refused unless 0 is in range.
            if literal == "1e-99999" and not self.schema.field_invalid(name, 0.0):
                text = b"NaN"
            body = b'{"' + name.encode() + b'": ' + text + b"}"
            return Case("bad_number", post_runs(body), expect={400, 422}, pipeline_ok=True)
        candidates = [-0.0, 2 ** 63, -2 ** 63 - 1, 2 ** 64, 10 ** 20, -1, 1e308, -1e308, 5e-324]
        if high is not None:
            candidates += [high + 1, high * 10 + 1, math.nextafter(float(high), math.inf)]
            if high_open:
                candidates.append(high)
        if low is not None:
            candidates += [low - 1, math.nextafter(float(low), -math.inf)]
            if low_open:
                candidates += [low, -0.0 if low == 0 else low]
        values = [v for v in candidates if self.schema.field_invalid(name, v)]
        value = rng.choice(values)
        text = ("-0" if value == 0 and math.copysign(1, value) < 0 and rng.random() < 0.5
                else json.dumps(value))
        body = b'{"' + name.encode() + b'": ' + text.encode() + b"}"
        return Case("bad_number", post_runs(body), expect={422}, field=name, pipeline_ok=True)

    def unknown_field(self, rng):
        name = rng.choice(self.schema.names)
        key = rng.choice([name.upper(), name.capitalize(), " " + name, name + " ", name + "\u0000",
                          name.replace("_", "-"), name + "s", "", "__proto__", "constructor",
                          "ξ" * rng.randint(1, 50), "\U0001F600", "a" * rng.randint(1, 300),
                          "".join(chr(rng.randint(0x21, 0x2FFF)) for _ in range(8))])
        if key in self.schema.properties or any(0xD800 <= ord(c) <= 0xDFFF for c in key):
            key = "unknown_" + name
        document = dict(harness.TINY_RUN)
        document[key] = rng.choice([1, None, "x", [], {}])
        return Case("unknown_field", post_runs(dumps(document)), expect={422}, field=key,
                    pipeline_ok=True)

    def huge_string(self, rng):
        room = self.limit - 200
        size = rng.choice([201, 1000, 10 ** 4, room // 4, room, rng.randint(201, room)])
        shape = rng.randrange(4)
        if shape == 0:  # a name too long
            document, field = {"name": "n" * size}, "name"
        elif shape == 1:  # a name of 201..n multi-byte characters
            document, field = {"name": "ξ" * min(size, room // 2)}, "name"
        elif shape == 2:  # a huge key
            key = "k" * size
            document, field = {key: 1}, key
        else:  # control characters
            document = {"name": rng.choice(["a\u0001b", "\u0000", "\u007f", "tab\there",
                                            "\u0085", "x\ny"])}
            field = "name"
        return Case("huge_string", post_runs(dumps(document)), expect={422}, field=field,
                    pipeline_ok=True)

    def duplicate_key(self, rng):
        name = rng.choice(self.schema.names)
        times = rng.choice([2, 3, 10, 1000])
        values = []
        for _ in range(times):
            for _ in range(50):
                value = self.wrong_value(rng, name)
                if self.schema.field_invalid(name, value):
                    break
            values.append(value)
        body = b"{" + b", ".join(b'"' + name.encode() + b'": ' + dumps(v) for v in values) + b"}"
        if len(body) > self.limit:
            body = body[:self.limit // 2]
            return Case("duplicate_key", post_runs(body), expect={400}, pipeline_ok=True)
        return Case("duplicate_key", post_runs(body), expect={422}, field=name, pipeline_ok=True)

    def content_type(self, rng):
        if rng.random() < 0.6:  # a refused media type with a valid body: 415
            media = rng.choice([b"text/plain", b"text/json", b"application/xml",
                                b"application/octet-stream", b"json", b"application/jsonp",
                                b"application/json5", b"application/json+xml", b"\xff\xfe", b"application/ json", b"image/png",
                                b"application/" + b"x" * 4000, b"*/*", b"application/*"])
            return Case("content_type", post_runs(self.valid_body(rng), media), expect={415},
                        pipeline_ok=True)
        # Missing, form or multipart types: the body must still be JSON, and it is not.
        # (An empty Content-Type is no Content-Type: httplib drops headers with empty values.)
        media = rng.choice([None, b"", b" ", b"application/x-www-form-urlencoded",
                            b"application/json",
                            b"multipart/form-data; boundary=xyz", b"multipart/form-data",
                            b"application/problem+json", b"APPLICATION/JSON; charset=latin1"])
        body = self.invalid_body(rng)
        if media is not None and media.startswith(b"application/x-www") and rng.random() < 0.5:
            body = b"grains=150&width=10&" + body  # a form is not JSON either
        return Case("content_type", post_runs(body, media), expect=None, pipeline_ok=True)

    def bad_query(self, rng):
        which = rng.randrange(5)
        if which == 0:
            value = rng.choice(["0", "-1", "101", "1000", "1e2", "abc", "", "%00", "9" * 30,
                                "%205", "5%20", "0x10", "+5", "1.5", "%FF", "5;", "١"])
            query, field = "limit=" + value, "limit"
        elif which == 1:
            value = rng.choice(["", "zz", "-1", "0", "f" * 16, "1" * 40, "%00", "%FF", "0x10",
                                "g", "+1", "-0", "%20" + "1", "ff%00"])
            query, field = "page_token=" + value, "page_token"
        elif which == 2:
            value = rng.choice(["", "queued,", ",", "QUEUED", "queued;running", "%FF", "done",
                                "queued,,running", "running%00", "x" * 5000, "succeeded,nope"])
            query, field = "status=" + value, "status"
        elif which == 3:
            name = rng.choice(["foo", "LIMIT", "limit%00", "%FF", "a" * 2000, "page", "every"])
            query, field = name + "=1", urllib.parse.unquote(name, errors="replace")
            if name == "limit%00":
                field = "limit\x00"
            if name in ("%FF",):
                field = None
        else:
            value = rng.choice(["0", "-1", "1000001", "abc", "1.5", "", "9" * 25, "%00", "1e3"])
            target = "/runs/%s/series?every=%s" % (self.run_id, value)
            if rng.random() < 0.3:
                value = rng.choice(["nan", "inf", "-inf", "abc", "", "1e999", "0x", "%FF"])
                target = "/runs/%s/network?theta=%s" % (self.run_id, value)
                return Case("bad_query", request("GET", target), expect={422}, field="theta",
                            pipeline_ok=True)
            return Case("bad_query", request("GET", target), expect={422}, field="every",
                        pipeline_ok=True)
        if rng.random() < 0.3:  # given twice, the first invalid (the first wins)
            query = query + "&" + query.split("=")[0] + "=1"
        if rng.random() < 0.2:
            query = "limit=5&" + query if field != "limit" else query
        return Case("bad_query", request("GET", "/runs?" + query), expect={422}, field=field,
                    pipeline_ok=True)

    def bad_id(self, rng):
        run_id = rng.choice(["zz", "0", "-1", "G" * 16, self.run_id.upper(), self.run_id + "0",
                             "0" * rng.randint(17, 4000), "%2e%2e", "..%2f..%2fdata",
                             "%2e%2e%2f%2e%2e%2fruns.sqlite3", "%FF%FE", "%00", "a%00b",
                             "%20", "ξ", "%E2%80%AE", "..", ".", "~root", "${jndi:x}",
                             "'%20OR%201=1--", "%22%3E%3Cscript%3E", "..%5c..%5c", "a;b"])
        suffix, method = rng.choice([("", "GET"), ("/texture", "GET"), ("/series", "GET"),
                                     ("/network", "GET"), ("/data.h5", "GET"),
                                     ("/cancel", "POST"), ("", "DELETE")])
        body = b"" if method == "POST" and rng.random() < 0.5 else None
        return Case("bad_id", request(method, "/runs/" + run_id + suffix, body=body),
                    expect={400, 404, 405, 414}, pipeline_ok=True,
                    forbid=(b"SQLite format", b"root:x:0:0"))

    def traversal(self, rng):
        target = rng.choice([
            "/../etc/passwd", "/../../../../../../etc/passwd", "/..%2f..%2fetc%2fpasswd",
            "/%2e%2e/%2e%2e/etc/passwd", "/%2e%2e%2f%2e%2e%2fetc%2fpasswd",
            "/%252e%252e/%252e%252e/etc/passwd", "/..\\..\\etc\\passwd", "/..%5c..%5cetc%5cpasswd",
            "/../data/runs.sqlite3", "/..%2fdata%2fruns.sqlite3", "/%2e%2e/data/runs.sqlite3",
            "/.%2e/data/runs.sqlite3", "/%2e./data/runs.sqlite3", "/./../data/runs.sqlite3",
            "/index.html/../../data/runs.sqlite3", "/index.html%00", "/index.html%00.js",
            "/%00/../etc/passwd", "/..%00/etc/passwd", "//etc/passwd", "///../etc/passwd",
            "/etc/passwd", "/%c0%ae%c0%ae/etc/passwd", "/..%c0%afetc/passwd", "/..;/etc/passwd",
            "http://127.0.0.1/../etc/passwd", "http://127.0.0.1/runs/../../etc/passwd",
            "http://evil.invalid/etc/passwd", "file:///etc/passwd", "/%3F/../../etc/passwd",
            "/runs/../../etc/passwd", "/index.html/", "/web/index.html", "/%2fetc%2fpasswd",
            "/" + "a/" * rng.randint(10, 3000) + "../" * 5 + "etc/passwd",
            "/" + "x" * rng.choice([255, 256, 4096, 8000]),
            "/" + "x" * rng.choice([9000, 20000, 65536, 256 * 1024]),
            "/" + "../" * rng.randint(100, 2000) + "etc/passwd",
            "/%" + "25" * rng.randint(1, 50) + "2e%2e/etc/passwd",
        ])
        method = "GET" if rng.random() < 0.9 else "HEAD"
        return Case("traversal", request(method, target), expect={400, 404, 405, 414},
                    head=method == "HEAD", pipeline_ok=len(target) < 8000 and method == "GET",
                    forbid=(b"SQLite format", b"root:x:0:0", b"granular reliability page"))

    def bad_method(self, rng):
        method = rng.choice([b"FOO", b"get", b"post", b"Get", b"TRACE", b"CONNECT", b"PROPFIND",
                             b"MKCOL", b"LOCK", b"COPY", b"MOVE", b"PURGE", b"SEARCH", b"QUERY",
                             b"G\x00ET", b"\xffGET", b"X" * rng.randint(20, 4000),
                             b"DELETE\x7f", b"PRI"])
        target = rng.choice([b"/", b"/runs", b"/healthz", b"/runs/" + self.run_id.encode(),
                             b"*", b"127.0.0.1:443", b"/index.html"])
        if method == b"PRI":  # the HTTP/2 connection preface
            data = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n"
        else:
            body = b"{}" if rng.random() < 0.3 else None
            data = request(method, target, body=body)
        return Case("bad_method", data, expect={400, 404, 405})

    def bad_version(self, rng):
        target = rng.choice([b"/", b"/runs", b"/healthz", b"/index.html"])
        line = rng.choice([
            b"GET " + target + b"\r\n",  # HTTP/0.9
            b"GET " + target + b"\r\n\r\n",
            b"GET " + target + b" HTTP/0.9\r\n\r\n",
            b"GET " + target + b" HTTP/2.0\r\nHost: x\r\n\r\n",
            b"GET " + target + b" HTTP/2\r\nHost: x\r\n\r\n",
            b"GET " + target + b" HTTP/3.0\r\n\r\n",
            b"GET " + target + b" HTTP/1.2\r\n\r\n",
            b"GET " + target + b" HTTP/1.10\r\n\r\n",
            b"GET " + target + b" HTTP/11\r\n\r\n",
            b"GET " + target + b" HTTP/1\r\n\r\n",
            b"GET " + target + b" http/1.1\r\n\r\n",
            b"GET " + target + b" HTTPS/1.1\r\n\r\n",
            b"GET " + target + b" HTTP/1.1 extra\r\n\r\n",
            b"GET  /nothing-here  HTTP/1.1\r\n\r\n",  # lenient parsers take these:
            b"GET\t/nothing-here\tHTTP/1.1\r\n\r\n",  # an unknown path, then
            b"GET " + target + b" HTTP/1.1\x00\r\n\r\n",
            b"GET " + target + b" HTTP/" + b"9" * 100 + b"\r\n\r\n",
        ])
        return Case("bad_version", line, expect={400, 404})

    def wrong_method(self, rng):
        path, methods = rng.choice([
            ("/healthz", ["POST", "PUT", "PATCH", "DELETE", "OPTIONS"]),
            ("/params", ["POST", "PUT", "PATCH", "DELETE", "OPTIONS"]),
            ("/runs", ["PUT", "PATCH", "DELETE", "OPTIONS"]),
            ("/runs/" + self.run_id, ["POST", "PUT", "PATCH", "OPTIONS"]),
            ("/runs/" + self.run_id + "/texture", ["POST", "PUT", "DELETE", "PATCH"]),
            ("/runs/" + self.run_id + "/series", ["POST", "DELETE"]),
            ("/runs/" + self.run_id + "/network", ["POST", "PUT"]),
            ("/runs/" + self.run_id + "/data.h5", ["POST", "DELETE"]),
            ("/runs/" + self.run_id + "/cancel", ["GET", "PUT", "DELETE", "PATCH"]),
            ("/", ["POST", "PUT", "DELETE", "PATCH"]),
            ("/index.html", ["POST", "PUT", "DELETE"]),
        ])
        method = rng.choice(methods)
        body = None
        if method in ("POST", "PUT", "PATCH") and rng.random() < 0.7:
            body = rng.choice([b"", b"{}", b'{"grains": 150}', b"x" * 1000])
        return Case("wrong_method", request(method, path, body=body), expect={404, 405},
                    pipeline_ok=method != "GET")

    def header_injection(self, rng):
        bad = rng.choice([
            b"X-A: value\rInjected: yes",  # a bare CR
            b"X-A: value\nInjected: yes",  # a bare LF
            b"X-A: a\x00b",
            b"NoColonHere",
            b"No Colon Here either",
            b" obs-fold: continuation",
            b"\tfolded",
            b": empty-name",
            b"X A: space in name",
            b"X-A : space before colon",
            b"X-\xff: byte",
            b"X-A: \xff\xfe\x00",
            b"Content-Type: application/json\r\n Content-Length: 5",
            b"X-A: a\r\n\r\nGET /runs HTTP/1.1",  # an injected second request
            b"Host: other\r\nHost: another",
        ])
        # An otherwise invalid request, whatever httplib makes of the line (see the docstring).
        # (Not a POST with the injected blank line: its Content-Length would come after it.)
        if rng.random() < 0.5 or b"\r\n\r\n" in bad:
            data = request("GET", "/nothing-here", [bad])
        else:
            data = post_runs(self.invalid_body(rng), headers=[bad], close=True)
        return Case("header_injection", data, expect=None)

    def bad_range(self, rng):
        value = rng.choice([b"bytes=garbage", b"bytes=5-1", b"bytes=-", b"items=0-1", b"bytes=",
                            b"bytes=0-1", b"bytes=0-1,3-4,5-6", b"bytes=-1",
                            b"bytes=" + b"0-1," * 120 + b"0-1", b"bytes=99999999999999999999-"])
        target = rng.choice(["/nothing-here", "/runs/" + self.run_id, "/runs?limit=0",
                             "/runs/zz/texture", "/runs/" + self.run_id + "/data.h5"])
        return Case("bad_range", request("GET", target, [(b"Range", value)]),
                    expect={404, 416, 422}, pipeline_ok=True)

    def expect_continue(self, rng):
        shape = rng.randrange(4)
        if shape == 0:  # oversized: refused before the body
            length = rng.choice([self.limit + 1, 10 ** 6, 10 ** 9, 2 ** 63, 10 ** 25])
            data = request("POST", "/runs", [(b"Expect", b"100-continue"),
                                             (b"Content-Length", str(length))])
            return Case("expect_continue", data, closed_ok=True, expect={400, 413})
        if shape == 1:
            data = request("POST", "/runs", [(b"Expect", b"100-continue"),
                                             (b"Transfer-Encoding", b"chunked")])
            return Case("expect_continue", data, closed_ok=True, expect={411})
        body = self.invalid_body(rng)
        expect = rng.choice([b"100-continue", b"100-CONTINUE", b"200-ok", b"", b"x" * 100])
        data = post_runs(body, headers=[(b"Expect", expect)])
        return Case("expect_continue", data, closed_ok=False, expect=None)

    def oversized(self, rng):
        shape = rng.randrange(5)
        if shape == 0:  # only announced
            length = rng.choice([self.limit + 1, self.limit * 2, 10 ** 9, 2 ** 63, 2 ** 64 - 1])
            data = request("POST", "/runs", [(b"Content-Type", b"application/json"),
                                             (b"Content-Length", str(length))])
            # 20 digits and more are "not a number" (400).
            return Case("oversized", data, closed_ok=True, expect={400, 413})
        if shape == 1:  # not a number the server reads
            # (Not an empty value: httplib drops the header, and a POST without a length has
            # no body; for /runs that is the paper's run.)
            length = rng.choice(["9" * 20, "1" + "0" * 30, "-1", "1e6", "0x10000", "65536.0",
                                 "+70000", "70000, 70000", "7 0000", "\xff"])
            data = request("POST", "/runs", [(b"Content-Length", length)], body=None)
            return Case("oversized", data + b"{}", closed_ok=True, expect={400})
        if shape == 2:  # the body actually sent
            size = rng.choice([self.limit + 1, self.limit + 1000, 2 * self.limit, 10 ** 6])
            body = b'{"name": "' + b"x" * (size - 12) + b'"}'
            return Case("oversized", post_runs(body), closed_ok=True, expect={413})
        if shape == 3:  # 10^5 and 10^6 '[' (beyond the limit)
            body = b"[" * rng.choice([10 ** 5, 10 ** 6])
            return Case("oversized", post_runs(body), closed_ok=True, expect={413})
        # a form body beyond httplib's own form limit (8 KiB), within ours
        body = b"a=" + b"x" * rng.randint(8200, self.limit - 10)
        return Case("oversized", post_runs(body, b"application/x-www-form-urlencoded"),
                    closed_ok=True, expect={400, 413})

    def chunked(self, rng):
        coding = rng.choice([b"chunked", b"ChUnKeD", b"CHUNKED", b"gzip, chunked",
                             b"chunked, chunked", b"identity", b"gzip", b" chunked ", b"x"])
        headers = [(b"Content-Type", b"application/json"), (b"Transfer-Encoding", coding)]
        body = b"2\r\n{}\r\n0\r\n\r\n"
        if rng.random() < 0.3:
            headers.append((b"Content-Length", str(len(body))))
        elif rng.random() < 0.3:
            body = b"ffffffff\r\n" + b"x" * rng.randint(0, 5000)  # a huge chunk, never sent
        if rng.random() < 0.1:
            body = b""  # no body at all
        target = rng.choice(["/runs", "/runs", "/runs/" + self.run_id + "/cancel", "/healthz"])
        method = "POST" if target != "/healthz" else rng.choice(["GET", "POST"])
        data = request(method, target, headers, body=body, length=False)
        return Case("chunked", data, closed_ok=True, expect={411})

    def huge_headers(self, rng):
        shape = rng.randrange(3)
        if shape == 0:  # one line beyond httplib's 8 KiB
            size = rng.choice([8193, 9000, 65536, 1 << 20])
            data = request("GET", "/runs", [(b"X-Huge", b"v" * size)])
            return Case("huge_headers", data, closed_ok=True, expect={400, 431})
        if shape == 1:  # thousands of small headers (an unknown path: 404 whatever is read)
            count = rng.choice([1000, 5000, 20000])
            data = request("GET", "/nothing-here",
                           [b"X-%d: %d" % (i, rng.randrange(10 ** 6)) for i in range(count)])
            return Case("huge_headers", data, closed_ok=True, expect={400, 404, 431})
        # many lines of nearly 8 KiB
        data = request("POST", "/runs",
                       [(b"X-%d" % i, b"v" * 8000) for i in range(rng.randint(10, 120))],
                       body=b"{")
        return Case("huge_headers", data, closed_ok=True, expect={400, 431})

    def garbage_line(self, rng):
        shape = rng.randrange(6)
        if shape == 0:
            line = bytes(rng.randrange(256) for _ in range(rng.randint(1, 200)))
            line = line.replace(b"\n", b"")
        elif shape == 1:  # a TLS ClientHello
            line = b"\x16\x03\x01\x02\x00\x01\x00\x01\xfc\x03\x03" + os.urandom(64)
            line = line.replace(b"\n", b"")
        elif shape == 2:
            line = rng.choice([b"", b" ", b"  ", b"\x00", b"GET", b"GET /", b"/ GET HTTP/1.1",
                               b"HTTP/1.1 200 OK", b"\xef\xbb\xbfGET / HTTP/1.1"])
        elif shape == 3:  # beyond 8 KiB: 414
            line = b"GET /" + b"a" * rng.choice([8200, 20000, 100000]) + b" HTTP/1.1"
        elif shape == 4:
            line = b"GET / HTTP/1.1" * rng.randint(2, 50)
        else:
            line = b"\r\n" * rng.randint(1, 3) + b"FOO"
        return Case("garbage_line", line + b"\r\n\r\n", closed_ok=True, expect={400, 404, 414})

    def length_lie_long(self, rng):
        # The Content-Length covers an invalid prefix; the rest reads as a garbage next request.
        body = self.invalid_body(rng)
        rest = rng.choice([b'"grains": 150}', b"x" * rng.randint(1, 5000), b"GET / HTTP/1.1"])
        data = post_runs(body)[:-len(body)] + body + rest + b"\r\n\r\n"
        return Case("length_lie_long", data, closed_ok=True, expect=None)

    def slow(self, rng):
        """A request the server can only end at its read timeout (10 s)."""
        shape = rng.randrange(5)
        if shape == 0:  # announced longer than sent
            body = b'{"grains": 150'
            data = request("POST", "/runs", [(b"Content-Length", str(len(body) + 100))]) + body
        elif shape == 1:
            data = request("POST", "/runs", [(b"Content-Length", str(self.limit))]) + b"{}"
        elif shape == 2:  # headers never finished
            data = b"GET /runs HTTP/1.1\r\nHost: x\r\n"
        elif shape == 3:  # a line without its newline
            data = rng.choice([b"GET /runs HTTP/1.1", b"\x16\x03\x01\x00\xa5\x01\x00", b"G"])
        else:  # 100-continue, then no body
            data = request("POST", "/runs", [(b"Expect", b"100-continue"),
                                             (b"Content-Length", b"50")])
        return Case("length_lie_short", data, closed_ok=True, expect=None)


# --- talking to the server ------------------------------------------------------------------

class Answer:
    def __init__(self, status, headers, body, raw_head):
        self.status, self.headers, self.body, self.raw_head = status, headers, body, raw_head

    def header(self, name):
        return self.headers.get(name.lower())

    def describe(self):
        return "%r" % (self.raw_head + b"\r\n\r\n" + self.body[:300])


class BadResponse(Exception):
    pass


def parse_answer(buffer, head, eof):
    """(Answer, bytes used) from the start of `buffer`, or None if it is not complete yet."""
    end = buffer.find(b"\r\n\r\n")
    if end < 0:
        if eof and buffer:
            raise BadResponse("an incomplete head: %r" % bytes(buffer[:300]))
        return None
    raw_head = bytes(buffer[:end])
    lines = raw_head.split(b"\r\n")
    match = re.match(rb"HTTP/1\.[01] (\d{3})( .*)?$", lines[0])
    if not match:
        raise BadResponse("not a status line: %r" % lines[0][:200])
    status = int(match.group(1))
    headers = {}
    for line in lines[1:]:
        name, colon, value = line.partition(b":")
        if not colon:
            raise BadResponse("a header line without a colon: %r" % line[:200])
        headers[name.strip().lower().decode("latin-1")] = value.strip().decode("latin-1")
    start = end + 4
    if head or status in (204, 304) or 100 <= status < 200:
        return Answer(status, headers, b"", raw_head), start
    if "transfer-encoding" in headers:
        body, used = bytearray(), start
        while True:
            line_end = buffer.find(b"\r\n", used)
            if line_end < 0:
                return None
            size = int(bytes(buffer[used:line_end]).split(b";")[0], 16)
            if len(buffer) < line_end + 2 + size + 2:
                return None
            body += buffer[line_end + 2:line_end + 2 + size]
            used = line_end + 2 + size + 2
            if size == 0:
                return Answer(status, headers, bytes(body), raw_head), used
    if "content-length" in headers:
        length = int(headers["content-length"])
        if len(buffer) < start + length:
            if eof:
                raise BadResponse("a body cut short: %d of %d bytes" %
                                  (len(buffer) - start, length))
            return None
        return Answer(status, headers, bytes(buffer[start:start + length]), raw_head), \
            start + length
    if not eof:
        return None
    return Answer(status, headers, bytes(buffer[start:]), raw_head), len(buffer)


class Connection:
    """A raw socket that sends while it reads (the server may answer before the body is in).
    With `half_close`, exchange() shuts down the write side (shutdown(SHUT_WR), a FIN) once all
    of `data` is sent, as `nc -N` and many HTTP/1.0 scripts do; the answer is still read."""

    def __init__(self, port, timeout):
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=timeout)
        self.sock.setblocking(False)
        self.buffer = bytearray()
        self.eof = None  # None, "closed" or "reset"
        self.timeout = timeout

    def exchange(self, data, heads, settle=None, half_close=False):
        """Sends `data`, reads len(heads) answers. Returns (answers, end): end is "ok", "closed",
        "reset" or "timeout" (fewer answers than asked), or "idle" when `settle` is given and
        nothing came for `settle` seconds after the first answer. `half_close`: shut down the
        write side once `data` is sent (no more requests can follow on this connection)."""
        answers = []
        sent = 0
        can_send = True
        deadline = time.monotonic() + self.timeout
        last_data = time.monotonic()
        while True:
            while len(answers) < len(heads):
                parsed = parse_answer(self.buffer, heads[len(answers)], self.eof is not None)
                if parsed is None:
                    break
                answer, used = parsed
                del self.buffer[:used]
                if 100 <= answer.status < 200:
                    continue  # 100 Continue: an interim answer
                answers.append(answer)
            if len(answers) == len(heads):
                return answers, "ok"
            if self.eof is not None:
                return answers, self.eof
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return answers, "timeout"
            if settle is not None and answers and sent == len(data):
                quiet = last_data + settle - time.monotonic()
                if quiet <= 0:
                    return answers, "idle"
                remaining = min(remaining, quiet)
            want_write = [self.sock] if can_send and sent < len(data) else []
            readable, writable, _ = select.select([self.sock], want_write, [], remaining)
            if readable:
                try:
                    chunk = self.sock.recv(1 << 16)
                except ConnectionResetError:
                    self.eof = "reset"
                    continue
                except BlockingIOError:
                    continue
                if chunk:
                    self.buffer += chunk
                    last_data = time.monotonic()
                else:
                    self.eof = "closed"
            if writable:
                try:
                    sent += self.sock.send(data[sent:sent + (1 << 16)])
                except BlockingIOError:
                    pass
                except (BrokenPipeError, ConnectionResetError):
                    can_send = False  # the server stopped reading; its answer may be in
                if half_close and sent == len(data):
                    try:
                        self.sock.shutdown(socket.SHUT_WR)
                    except OSError:
                        pass  # reset meanwhile: the answer, if any, is still read
                    can_send = False

    def close(self):
        try:
            self.sock.close()
        except OSError:
            pass


# --- judging answers ------------------------------------------------------------------------

def judge(case, answer):
    """None if the answer is acceptable for the case, else what is wrong."""
    if not 400 <= answer.status <= 499:
        return "status %d, not 4xx" % answer.status
    if case.expect is not None and answer.status not in case.expect:
        return "status %d, expected one of %s" % (answer.status, sorted(case.expect))
    media = (answer.header("content-type") or "").split(";")[0].strip().lower()
    if media != "application/problem+json":
        return "Content-Type %r, not application/problem+json" % answer.header("content-type")
    for pattern in case.forbid:
        if pattern in answer.body:
            return "the answer contains %r" % pattern
    if case.head:
        return None
    try:
        problem = json.loads(answer.body)
    except ValueError as error:
        return "the body is not JSON (%s)" % error
    if not isinstance(problem, dict):
        return "the body is not a JSON object"
    if problem.get("status") != answer.status:
        return "body status %r != HTTP status %d" % (problem.get("status"), answer.status)
    if not isinstance(problem.get("title"), str) or not problem["title"]:
        return "no title"
    if problem.get("type") == "about:blank" and problem["title"] == "Error":
        return "the title of an about:blank problem is not the status phrase"
    if answer.status == 405 and not answer.header("allow"):
        return "a 405 without Allow"
    if case.field is not None and answer.status == 422:
        fields = [e.get("field") for e in problem.get("errors", []) if isinstance(e, dict)]
        if case.field not in fields:
            return "the 422 does not name %r (it names %r)" % (case.field, fields[:5])
    return None


# The two ways a request is sent: the write side kept open until the answer is in (as a
# browser does), or half-closed, shutdown(SHUT_WR) once the request is written (`nc -N`,
# HTTP/1.0 scripts: sendall, shutdown, read). httplib 0.11 dropped most answers to the second.
WAYS = ("open", "half-closed")
WAY_TITLES = {"open": "write side kept open", "half-closed": "half-closed (SHUT_WR)"}


def way_of(choice, index):
    """How exchange `index` is sent: `choice` is --way; "both" alternates by the index (even:
    kept open, odd: half-closed), so --only INDEX replays an exchange the same way."""
    if choice != "both":
        return choice
    return WAYS[index % 2]


class WayTally:
    """What the requests sent one way got."""

    def __init__(self):
        self.requests = 0
        self.exchanges = 0
        self.answered = 0
        self.statuses = collections.Counter()
        self.per_category = collections.Counter()
        self.closed = collections.Counter()  # per category: closed by a limit (accepted)
        self.unanswered = 0  # closed, reset or timed out where no closing is accepted
        self.pipeline_lost = 0  # pipelined requests after the first left unanswered by httplib
        self.slow_times = []
        self.new_runs = set()  # runs that appeared while this way's requests were sent
        self.accepted = set()  # ids of the 202s received


class Tally:
    def __init__(self):
        self.lock = threading.Lock()
        self.requests = 0
        self.exchanges = 0
        self.per_category = collections.Counter()
        self.statuses = collections.Counter()
        self.closed = collections.Counter()  # per category
        self.pipeline_lost = 0  # pipelined requests without an answer (httplib drops them)
        self.pipelined = 0
        self.kept_alive = 0
        self.failures = []
        self.slowest = 0.0
        self.ways = {way: WayTally() for way in WAYS}

    def fail(self, text):
        with self.lock:
            self.failures.append(text)


def describe(case, seed, index, sub, end=None, answer=None, problem=None, way="open"):
    text = "category %s, seed %d, index %d%s, %s: %s\n    request: %r" % (
        case.category, seed, index, "" if sub is None else ".%d" % sub, WAY_TITLES[way],
        problem or end, case.data[:200])
    if answer is not None:
        text += "\n    answer: " + answer.describe()
    elif end is not None:
        text += "\n    answer: none (%s)" % end
    return text


def record(tally, case, seed, index, sub, answer, end, way):
    """Counts one request's outcome; returns False if it failed."""
    counts = tally.ways[way]
    with tally.lock:
        tally.requests += 1
        tally.per_category[case.category] += 1
        counts.requests += 1
        counts.per_category[case.category] += 1
        if answer is not None:
            tally.statuses[answer.status] += 1
            counts.answered += 1
            counts.statuses[answer.status] += 1
            if answer.status == 202:
                try:
                    counts.accepted.add(json.loads(answer.body)["id"])
                except (ValueError, KeyError, TypeError):
                    pass
        elif end in ("closed", "reset") and case.closed_ok:
            tally.closed[case.category] += 1
            counts.closed[case.category] += 1
        elif end in ("closed", "reset", "timeout"):
            counts.unanswered += 1
    if answer is not None:
        problem = judge(case, answer)
        if problem:
            tally.fail(describe(case, seed, index, sub, answer=answer, problem=problem, way=way))
            return False
        return True
    if end in ("closed", "reset") and case.closed_ok:
        return True
    problem = {"timeout": "no answer within %.0f s (a hang)" % TIMEOUT}.get(
        end, "the connection was %s without an answer" % end)
    tally.fail(describe(case, seed, index, sub, end=end, problem=problem, way=way))
    return False


def case_rng(seed, index, kind="x"):
    return random.Random("%d:%s:%d" % (seed, kind, index))


def run_exchange(port, generator, seed, index, tally, way):
    """One exchange: usually one request on a fresh connection; sometimes 2..8 pipelined or
    sent one after the other on a kept-alive connection. `way`: "half-closed" shuts down the
    write side after the last request of each connection (the only one, or all of a pipeline,
    or the last of a kept-alive sequence); the bytes sent are the same either way."""
    rng = case_rng(seed, index)
    style = rng.random()
    started = time.monotonic()
    half_close = way == "half-closed"
    try:
        if style < 0.85:
            case = generator.one(rng)
            connection = Connection(port, TIMEOUT)
            try:
                answers, end = connection.exchange(case.data, [case.head], half_close=half_close)
            except BadResponse as error:
                answers, end = [], "a malformed answer: %s" % error
            finally:
                connection.close()
            record(tally, case, seed, index, None, answers[0] if answers else None, end, way)
        elif style < 0.93:
            pipeline(port, generator, rng, seed, index, tally, way)
        else:
            kept_alive(port, generator, rng, seed, index, tally, way)
    finally:
        with tally.lock:
            tally.exchanges += 1
            tally.ways[way].exchanges += 1
            tally.slowest = max(tally.slowest, time.monotonic() - started)


def kept_alive(port, generator, rng, seed, index, tally, way):
    """2..8 requests one after the other on one connection (a new one after a close)."""
    cases = [generator.pipelinable(rng) for _ in range(rng.randint(2, 8))]
    with tally.lock:
        tally.kept_alive += 1
    connection = Connection(port, TIMEOUT)
    try:
        for sub, case in enumerate(cases):
            last = sub == len(cases) - 1
            try:
                got, end = connection.exchange(case.data, [case.head],
                                               half_close=last and way == "half-closed")
            except BadResponse as error:
                got, end = [], "a malformed answer: %s" % error
            if not record(tally, case, seed, index, sub, got[0] if got else None, end, way):
                return
            if not got or (got[0].header("connection") or "").lower() == "close":
                connection.close()
                connection = Connection(port, TIMEOUT)
    finally:
        connection.close()


# Any answer at all must still be a 4xx problem: what a pipelined request after the first gets.
ANY_4XX = Case("pipelined", b"", expect=None)


def pipeline(port, generator, rng, seed, index, tally, way):
    """2..8 requests in one write. httplib 0.11 reads up to 4 KiB ahead into a buffer that it
    drops after each request, so only the first answer is certain: it is judged against its
    request, and whatever else comes back must be 4xx problems too (requests lost in the drop
    are counted; a request cut by it reads as garbage)."""
    cases = [generator.pipelinable(rng) for _ in range(rng.randint(2, 8))]
    with tally.lock:
        tally.pipelined += 1
    connection = Connection(port, TIMEOUT)
    try:
        try:
            answers, end = connection.exchange(b"".join(c.data for c in cases),
                                               [c.head for c in cases], settle=0.25,
                                               half_close=way == "half-closed")
        except BadResponse as error:
            answers, end = [], "a malformed answer: %s" % error
    finally:
        connection.close()
    if not record(tally, cases[0], seed, index, 0, answers[0] if answers else None, end, way):
        return
    counts = tally.ways[way]
    for sub, case in enumerate(cases[1:], 1):
        with tally.lock:
            tally.requests += 1
            tally.per_category[case.category] += 1
            counts.requests += 1
            counts.per_category[case.category] += 1
    for sub, answer in enumerate(answers[1:], 1):
        with tally.lock:
            tally.statuses[answer.status] += 1
            counts.answered += 1
            counts.statuses[answer.status] += 1
        problem = judge(ANY_4XX, answer)
        if problem:
            tally.fail(describe(cases[min(sub, len(cases) - 1)], seed, index, sub,
                                answer=answer, problem="pipelined: " + problem, way=way))
            return
    with tally.lock:
        tally.pipeline_lost += max(0, len(cases) - len(answers))
        counts.pipeline_lost += max(0, len(cases) - len(answers))


def run_slow(port, generator, seed, index, tally, way):
    """A slow case; half-closed, the server sees the end of the request at once instead of
    waiting for the rest until its read timeout."""
    rng = case_rng(seed, index, "slow")
    case = generator.slow(rng)
    started = time.monotonic()
    connection = Connection(port, TIMEOUT)
    try:
        answers, end = connection.exchange(case.data, [False], half_close=way == "half-closed")
    except BadResponse as error:
        answers, end = [], "a malformed answer: %s" % error
    finally:
        connection.close()
    elapsed = time.monotonic() - started
    with tally.lock:
        tally.ways[way].slow_times.append(elapsed)
    if record(tally, case, seed, index, None, answers[0] if answers else None, end, way) and \
            elapsed > SLOW_LIMIT:
        tally.fail(describe(case, seed, index, None, end=end, way=way,
                            problem="ended after %.1f s, beyond %.0f s" % (elapsed, SLOW_LIMIT)))


# --- the suite ------------------------------------------------------------------------------

def body_limit(client):
    """The server's body limit, from the detail of its 413."""
    answer = client.request("POST", "/runs", body=None,
                            headers={"Content-Length": str(10 ** 12),
                                     "Content-Type": "application/json"})
    check(answer.status == 413, "an announced 10^12-byte body: %d, not 413" % answer.status)
    client.close()
    match = re.search(r"(\d+) bytes", answer.json().get("detail", ""))
    return int(match.group(1)) if match else 64 * 1024


def sanitizer_reports(path):
    try:
        with open(path, errors="replace") as f:
            text = f.read()
    except FileNotFoundError:
        return []
    return [line for line in text.splitlines()
            if "Sanitizer" in line or "runtime error:" in line or "terminate called" in line]


def sanitized(binary):
    """True for a binary built with AddressSanitizer."""
    with open(binary, "rb") as f:
        return b"__asan_init" in f.read()


def parse_args():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--server", required=True, help="the granular-server binary")
    parser.add_argument("--count", type=int, default=10000, help="requests to send")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--threads", type=int, default=6)
    parser.add_argument("--only", type=int, default=None, help="replay one exchange index")
    parser.add_argument("--only-slow", type=int, default=None,
                        help="replay one slow case (length_lie_short) by its index")
    parser.add_argument("--rss-growth-mib", type=float, default=64.0)
    parser.add_argument("--malloc-arena-max", type=int, default=2,
                        help="MALLOC_ARENA_MAX of the server (0: glibc's default)")
    parser.add_argument("--run-timeout", type=float, default=300.0,
                        help="seconds for the final tiny run")
    parser.add_argument("--way", choices=("both",) + WAYS, default="both",
                        help="how the requests are sent: both (even indices with the write "
                             "side kept open, odd ones half-closed), open or half-closed")
    parser.add_argument("--valid", type=int, default=50,
                        help="valid POST /runs, and as many GETs, sent each way at the end")
    parser.add_argument("--verbose", action="store_true")
    return parser.parse_args()


def main():
    args = parse_args()
    work = harness.work_dir("bad-input")
    env = {"MALLOC_ARENA_MAX": str(args.malloc_arena_max)} if args.malloc_arena_max else {}
    server = harness.Server(os.path.abspath(args.server), os.path.join(work, "data"),
                            harness.web_dir(work), args=["--workers", "1"], env=env)
    server.start()
    log("granular-server at %s (pid %d); work dir %s" % (server.url, server.pid, work))
    try:
        suite(args, server)
    finally:
        if server.process is not None:
            if server.alive():
                server.stop()
            else:
                server.kill9()
    reports = sanitizer_reports(server.log_path)
    check(not reports, "the server log has sanitizer reports:\n  " + "\n  ".join(reports[:20]))


def send_way(args, server, generator, tally, way, share, warm):
    """`share` requests sent `way`: its slow cases all at once in their own threads (they
    overlap the rest), the other exchanges from --threads threads."""
    step, first = (2, WAYS.index(way)) if args.way == "both" else (1, 0)
    slow_count = max(6, args.count // 1000)
    slow_threads = [threading.Thread(target=run_slow, daemon=True,
                                     args=(server.port, generator, args.seed, j, tally, way))
                    for j in range(slow_count) if way_of(args.way, j) == way]
    for thread in slow_threads:
        thread.start()

    counts = tally.ways[way]
    next_position = [0]
    index_lock = threading.Lock()
    warm_at = args.count // 10
    started = time.monotonic()

    def worker():
        while True:
            with index_lock:
                if counts.requests >= share or len(tally.failures) >= 50:
                    return
                index = first + step * next_position[0]
                next_position[0] += 1
            run_exchange(server.port, generator, args.seed, index, tally, way)
            if warm["rss"] is None and tally.requests >= warm_at:
                with index_lock:
                    if warm["rss"] is None:
                        warm["rss"] = server.memory_kib()
            if args.verbose and index % 1000 < step:
                log("  %s: %d requests, %.1f s" % (way, counts.requests,
                                                   time.monotonic() - started))

    threads = [threading.Thread(target=worker, daemon=True) for _ in range(args.threads)]
    for thread in threads:
        thread.start()
    for thread in threads + slow_threads:
        thread.join()
    return len(slow_threads)


def valid_post(way, index):
    """A valid tiny run, named after its way and index, in one of three framings."""
    body = dumps(dict(harness.TINY_RUN, name="valid %s %d" % (way, index)))
    headers = [(b"Content-Type", b"application/json")]
    if index % 3 == 0:
        return request("POST", "/runs", headers, body)
    if index % 3 == 1:
        return request("POST", "/runs", headers, body, close=True)
    return request("POST", "/runs", headers, body, version=b"HTTP/1.0")


def valid_get(index, accepted):
    targets = ["/healthz", "/runs?limit=5", "/params", "/"]
    if accepted:
        targets.append("/runs/" + accepted[index % len(accepted)])
    return request("GET", targets[index % len(targets)],
                   close=index % 2 == 1 or None)


def send_valid(args, server, client, way):
    """--valid valid POST /runs, then as many valid GETs, each on a fresh connection sent
    `way`: each must be answered (202 with its run, 200), and the runs that appear must be
    exactly those of the 202s. The runs are then cancelled."""
    outcome = {"sent": collections.Counter(), "answered": collections.Counter(),
               "ok": collections.Counter(), "unanswered": collections.Counter(),
               "failures": [], "accepted": set()}
    lock = threading.Lock()
    before = {run["id"] for run in harness.all_runs(client)}

    def send(kind, data, expected):
        connection = Connection(server.port, TIMEOUT)
        try:
            answers, end = connection.exchange(data, [False], half_close=way == "half-closed")
        except BadResponse as error:
            answers, end = [], "a malformed answer: %s" % error
        finally:
            connection.close()
        with lock:
            outcome["sent"][kind] += 1
            if not answers:
                outcome["unanswered"][kind] += 1
                outcome["failures"].append("valid %s, %s: no answer (%s)\n    request: %r" % (
                    kind, WAY_TITLES[way], end, data[:200]))
                return
            answer = answers[0]
            outcome["answered"][kind] += 1
            if answer.status != expected:
                outcome["failures"].append("valid %s, %s: status %d, expected %d\n    "
                                           "request: %r\n    answer: %s" % (
                                               kind, WAY_TITLES[way], answer.status, expected,
                                               data[:200], answer.describe()))
                return
            outcome["ok"][kind] += 1
            if kind == "POST /runs":
                outcome["accepted"].add(json.loads(answer.body)["id"])

    def in_threads(jobs):
        jobs = list(jobs)
        pending = collections.deque(jobs)

        def worker():
            while True:
                with lock:
                    if not pending:
                        return
                    job = pending.popleft()
                send(*job)

        threads = [threading.Thread(target=worker, daemon=True) for _ in range(args.threads)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()

    in_threads(("POST /runs", valid_post(way, i), 202) for i in range(args.valid))
    accepted = sorted(outcome["accepted"])
    in_threads(("GET", valid_get(i, accepted), 200) for i in range(args.valid))
    client.close()
    after = {run["id"] for run in harness.all_runs(client)}
    outcome["new_runs"] = after - before
    for run_id in sorted(outcome["new_runs"]):
        cancel = client.request("POST", "/runs/%s/cancel" % run_id)
        check(cancel.status in (200, 409), "cancel %s: %d %r" % (run_id, cancel.status,
                                                                 cancel.body[:200]))
    harness.wait_terminal(client, sorted(outcome["new_runs"]), args.run_timeout)
    return outcome


def suite(args, server):
    client = server.client(timeout=30)
    schema = Schema(client.get_json("/params"))
    limit = body_limit(client)
    run_id = "%016x" % random.Random(args.seed).getrandbits(64)
    generator = Generator(schema, limit, run_id)
    tally = Tally()
    ways = list(WAYS) if args.way == "both" else [args.way]
    log("body limit %d bytes; %d fields; seed %d; %d requests on %d threads, %s" %
        (limit, len(schema.names), args.seed, args.count, args.threads,
         "half of them half-closed (the odd indices)" if args.way == "both"
         else "all " + WAY_TITLES[args.way]))

    if args.only is not None or args.only_slow is not None:
        if args.only_slow is not None:
            args.only = args.only_slow
            way = way_of(args.way, args.only_slow)
            run_slow(server.port, generator, args.seed, args.only_slow, tally, way)
        else:
            way = way_of(args.way, args.only)
            run_exchange(server.port, generator, args.seed, args.only, tally, way)
        for failure in tally.failures:
            log("FAILED " + failure)
        check(not tally.failures, "exchange %d (%s) failed" % (args.only, WAY_TITLES[way]))
        log("exchange %d (%s): %d request(s), statuses %s, closed %s" % (
            args.only, WAY_TITLES[way], tally.requests, dict(tally.statuses),
            dict(tally.closed)))
        return

    started = time.monotonic()
    warm = {"rss": None}
    slow_count = 0
    runs_before = {run["id"] for run in harness.all_runs(client)}
    for position, way in enumerate(ways):
        # One way after the other, each its share of the requests, so that a run that appears
        # (none may) is known by the way of the requests that made it.
        share = args.count // len(ways) + (1 if position < args.count % len(ways) else 0)
        slow_count += send_way(args, server, generator, tally, way, share, warm)
        check(server.alive(), "the server died (exit code %s); see %s" %
              (server.process.poll(), server.log_path))
        client.close()
        runs_after = {run["id"] for run in harness.all_runs(client)}
        tally.ways[way].new_runs = runs_after - runs_before
        runs_before = runs_after
    elapsed = time.monotonic() - started

    rss_end, hwm_end = server.memory_kib()
    rss_warm = (warm["rss"] or (rss_end, hwm_end))[0]

    client = server.client(timeout=30)
    health = client.request("GET", "/healthz")
    runs = harness.all_runs(client) if health.status == 200 else []

    log("")
    log("bad input, seed %d: %d requests in %d exchanges (%d pipelined, %d kept-alive), "
        "%.1f s" % (args.seed, tally.requests, tally.exchanges + slow_count, tally.pipelined,
                    tally.kept_alive, elapsed))
    log("  per category:         all%s" % "".join("   %-17s" % way for way in ways))
    for category, count in sorted(tally.per_category.items()):
        columns = ""
        for way in ways:
            counts = tally.ways[way]
            closed = counts.closed.get(category, 0)
            columns += "   %6d %10s" % (counts.per_category.get(category, 0),
                                        "(%d closed)" % closed if closed else "")
        log("    %-17s %6d%s" % (category, count, columns))
    log("  answers by status: " + ", ".join("%d: %d" % item
                                            for item in sorted(tally.statuses.items())))
    log("  closed by a limit: %d; pipelined requests left unanswered by httplib: %d" %
        (sum(tally.closed.values()), tally.pipeline_lost))
    for way in ways:
        counts = tally.ways[way]
        log("  %s: answers by status: %s" % (WAY_TITLES[way], ", ".join(
            "%d: %d" % item for item in sorted(counts.statuses.items()))))
        if counts.slow_times:
            log("  %s: %d slow cases, ended after %.1f..%.1f s" % (
                WAY_TITLES[way], len(counts.slow_times), min(counts.slow_times),
                max(counts.slow_times)))
    log("  slowest other exchange %.2f s" % tally.slowest)
    log("  server RSS: %.1f MiB after warm-up, %.1f MiB at the end (growth %+.1f MiB, bound "
        "%.0f); peak (VmHWM) %.1f MiB" % (rss_warm / 1024, rss_end / 1024,
                                          (rss_end - rss_warm) / 1024, args.rss_growth_mib,
                                          hwm_end / 1024))
    # The worst first: a 5xx, then a 2xx/3xx, then the rest.
    def severity(text):
        match = re.search(r": status (\d)\d\d, not 4xx", text)
        return {"5": 0, "2": 1, "3": 1}.get(match.group(1), 2) if match else 3

    def report_failures(failures, name):
        for failure in failures[:20]:
            log("FAILED " + failure)
        if len(failures) > 20:
            path = os.path.join(os.path.dirname(server.data), name)
            with open(path, "w") as f:
                f.write("\n".join(failures) + "\n")
            log("... and %d more failures, all in %s" % (len(failures) - 20, path))

    def figures(valid):
        """The table of both ways, in Markdown (for docs/reliability.md)."""
        log("")
        log("| requests | sent | answered | closed by a limit | pipelined, left by httplib "
            "| no answer (failures) | runs without their 202 |")
        log("|---|---|---|---|---|---|---|")
        for way in ways:
            counts = tally.ways[way]
            log("| bad input, %s | %s | %s | %s | %s | %s | %s |" % (
                WAY_TITLES[way], f"{counts.requests:,}", f"{counts.answered:,}",
                f"{sum(counts.closed.values()):,}", f"{counts.pipeline_lost:,}",
                f"{counts.unanswered:,}", len(counts.new_runs - counts.accepted)))
        for way, outcome in valid:
            log("| valid POST /runs + GET, %s | %d + %d | %d + %d | - | - | %d | %d |" % (
                WAY_TITLES[way], outcome["sent"]["POST /runs"], outcome["sent"]["GET"],
                outcome["answered"]["POST /runs"], outcome["answered"]["GET"],
                sum(outcome["unanswered"].values()),
                len(outcome["new_runs"] - outcome["accepted"])))
        log("")

    failures = sorted(tally.failures, key=severity)
    report_failures(failures, "failures.txt")

    # Valid requests, each way: each must be answered, and no run may exist without its 202.
    # Sent even when bad input failed, so that the table below is complete.
    valid = []
    for way in ways if args.valid > 0 and health.status == 200 else []:
        outcome = send_valid(args, server, client, way)
        valid.append((way, outcome))
        log("  valid, %s: %d POST /runs, %d answered 202; %d GETs, %d answered 200; "
            "runs that appeared %d, without their 202 %d, 202s without a run %d" % (
                WAY_TITLES[way], outcome["sent"]["POST /runs"],
                outcome["ok"]["POST /runs"], outcome["sent"]["GET"],
                outcome["ok"]["GET"], len(outcome["new_runs"]),
                len(outcome["new_runs"] - outcome["accepted"]),
                len(outcome["accepted"] - outcome["new_runs"])))
    figures(valid)
    for way, outcome in valid:
        report_failures(outcome["failures"], "valid-failures-%s.txt" % way)

    check(not tally.failures, "%d request(s) got an unacceptable answer" % len(tally.failures))
    check(tally.requests >= args.count, "only %d requests were sent" % tally.requests)
    if sanitized(args.server):
        log("  (the RSS bound is not checked under ASan: its quarantine holds freed memory)")
    else:
        check(rss_end - rss_warm <= args.rss_growth_mib * 1024,
              "the server's RSS grew by %.1f MiB after the warm-up" %
              ((rss_end - rss_warm) / 1024))
    check(health.status == 200, "GET /healthz: %d %r" % (health.status, health.body[:200]))
    for way in ways:
        made = sorted(tally.ways[way].new_runs)
        check(not made, "bad input sent %s created %d run(s): %s" % (
            WAY_TITLES[way], len(made), made[:5]))
    check(not runs, "bad input created %d run(s): %s" % (len(runs), [r["id"] for r in runs[:5]]))
    for way, outcome in valid:
        check(not outcome["failures"], "%d valid request(s) sent %s failed" % (
            len(outcome["failures"]), WAY_TITLES[way]))
        check(outcome["new_runs"] == outcome["accepted"],
              "valid POST /runs sent %s: %d run(s) exist without their 202 (%s), %d 202(s) "
              "without a run" % (WAY_TITLES[way], len(outcome["new_runs"] - outcome["accepted"]),
                                 sorted(outcome["new_runs"] - outcome["accepted"])[:5],
                                 len(outcome["accepted"] - outcome["new_runs"])))

    # The service still works.
    answer = client.request("POST", "/runs", body=harness.TINY_RUN)
    check(answer.status == 202, "POST /runs of a tiny run: %d %r" % (answer.status,
                                                                    answer.body[:300]))
    run_id = answer.json()["id"]
    done = harness.wait_terminal(client, [run_id], args.run_timeout)[run_id]
    check(done["status"] == "succeeded", "the tiny run ended %s: %s" % (done["status"],
                                                                        done.get("error")))
    texture = client.request("GET", "/runs/%s/texture" % run_id)
    check(texture.status == 200, "GET texture of the tiny run: %d" % texture.status)
    log("  afterwards: a tiny run succeeded (%s), its texture 200; /healthz 200" % run_id)
    log("PASS")


if __name__ == "__main__":
    harness.main(main)
