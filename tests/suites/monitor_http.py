#!/usr/bin/env python3
"""The live monitor's HTTP server against what a browser does not send
(docs/monitor.md, "The HTTP side").

usage: monitor_http.py MARIE_BINARY

Starts `marie run --monitor 0 --monitor-control --monitor-paused` on the
quick start's plan (held paused, so the server stays up), then talks to it
over raw sockets: an oversized header (431), a body over the limit (413), a
client that sends nothing (closed by the server), one that stops halfway
(408), a method other than GET and POST (405), garbage (400), a request
split across many small writes, two requests on one keep-alive connection,
`Connection: close`, and more connections than the server takes at once.
After each the page's own requests are still answered; then the page's
stop ends the run (exit 130). Deadlines are generous and nothing is timed.
The process is killed whatever happens.
"""
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
QUICKSTART = os.path.join(REPO, "examples", "quickstart")
DEADLINE = 30.0  # seconds: generous, not a measure
FAILURES = []


def check(condition, message):
    print(("ok: " if condition else "FAIL: ") + message)
    if not condition:
        FAILURES.append(message)
    return condition


def receive_all(sock, until=None):
    """What the server sends until it closes (or `until` appears)."""
    sock.settimeout(DEADLINE)
    data = b""
    began = time.time()
    while time.time() - began < DEADLINE:
        if until is not None and until in data:
            break
        try:
            chunk = sock.recv(65536)
        except (ConnectionResetError, socket.timeout):
            break
        if not chunk:
            break
        data += chunk
    return data


def status_of(answer):
    m = re.match(rb"HTTP/1\.1 (\d{3}) ", answer)
    return int(m.group(1)) if m else None


class Run:
    def __init__(self, marie):
        self.process = subprocess.Popen(
            [marie, "run", os.path.join(QUICKSTART, "delivery.plan"), "--world",
             os.path.join(QUICKSTART, "delivery.world"), "--quiet", "--monitor", "0",
             "--monitor-control", "--monitor-paused"],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True)
        found = threading.Event()
        self.lines = []
        self.address = None

        def read():
            for line in self.process.stderr:
                self.lines.append(line)
                m = re.search(r"monitor at http://([^:/]+):(\d+)/", line)
                if m and self.address is None:
                    self.address = (m.group(1), int(m.group(2)))
                    found.set()
            found.set()

        threading.Thread(target=read, daemon=True).start()
        if not found.wait(4 * DEADLINE) or self.address is None:
            raise RuntimeError("marie named no address: " + "".join(self.lines))

    def connect(self):
        return socket.create_connection(self.address, timeout=DEADLINE)

    def exchange(self, request):
        with self.connect() as s:
            s.sendall(request)
            return receive_all(s)

    def url(self, path):
        return "http://%s:%d%s" % (self.address[0], self.address[1], path)

    def still_answers(self, after):
        try:
            with urllib.request.urlopen(self.url("/api/state"), timeout=DEADLINE) as r:
                check(r.status == 200 and r.headers["Cache-Control"] == "no-store",
                      f"the page's requests are still answered after {after}")
        except (urllib.error.URLError, OSError) as e:
            check(False, f"the page's requests are still answered after {after} ({e})")

    def kill(self):
        if self.process.poll() is None:
            os.killpg(self.process.pid, signal.SIGKILL)
            self.process.wait()


def cases(run):
    answer = run.exchange(b"GET / HTTP/1.1\r\nHost: x\r\nX-Big: " + b"a" * 100_000 + b"\r\n\r\n")
    check(status_of(answer) == 431, f"an oversized header is 431 ({answer[:40]!r})")
    run.still_answers("an oversized header")

    answer = run.exchange(b"POST /api/control?do=step HTTP/1.1\r\nContent-Length: 100000\r\n\r\n"
                          + b"x" * 100_000)
    check(status_of(answer) == 413, f"a body over the limit is 413 ({answer[:40]!r})")

    with run.connect() as silent:
        check(receive_all(silent) == b"", "a client that sends nothing is closed by the server")
    run.still_answers("a silent client")

    with run.connect() as halfway:
        halfway.sendall(b"GET /api/state HTTP/1.1\r\nHost: x\r\n")
        answer = receive_all(halfway)
        check(status_of(answer) == 408, f"a request left halfway is 408 ({answer[:40]!r})")

    answer = run.exchange(b"DELETE /api/state HTTP/1.1\r\nHost: x\r\n\r\n")
    check(status_of(answer) == 405 and b"\r\nAllow: GET, POST\r\n" in answer,
          f"a method other than GET and POST is 405 ({answer[:40]!r})")
    answer = run.exchange(b"GET /api/control HTTP/1.1\r\nHost: x\r\n\r\n")
    check(status_of(answer) == 405 and b"\r\nAllow: POST\r\n" in answer,
          f"GET of the control is 405 ({answer[:40]!r})")
    answer = run.exchange(b"\x00\xff NOT HTTP AT ALL\r\n\r\n")
    check(status_of(answer) == 400, f"garbage is 400 ({answer[:40]!r})")
    run.still_answers("bad requests")

    with run.connect() as split:
        split.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        request = b"GET /api/structure HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n"
        for i in range(len(request)):
            split.sendall(request[i:i + 1])
            time.sleep(0.002)
        answer = receive_all(split)
        check(status_of(answer) == 200 and b'"mode":"live"' in answer,
              "a request split across many small writes is answered")

    with run.connect() as kept:
        kept.sendall(b"GET /api/state HTTP/1.1\r\nHost: x\r\n\r\n")
        first = receive_all(kept, b"\r\n\r\n")
        check(status_of(first) == 200 and b"Connection: keep-alive" in first,
              "the first request of a connection keeps it open")
        length = int(re.search(rb"Content-Length: (\d+)", first).group(1))
        body = first.split(b"\r\n\r\n", 1)[1]
        while len(body) < length:
            body += kept.recv(65536)
        kept.sendall(b"GET /monitor.css HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
        second = receive_all(kept)  # ends: the server closes
        check(status_of(second) == 200 and b"Connection: close" in second,
              "a second request on the same connection, and Connection: close honoured")

    held = []
    try:
        for _ in range(64):  # each left open after its answer
            held.append(run.connect())
            held[-1].sendall(b"GET /api/state HTTP/1.1\r\nHost: x\r\n\r\n")
        answers = [status_of(receive_all(s, b"\r\n\r\n")) for s in held]
        check(200 in answers and 503 in answers and set(answers) <= {200, 503},
              f"beyond its connections the server answers 503 ({answers.count(200)} answered, "
              f"{answers.count(503)} refused)")
    finally:
        for s in held:
            s.close()
    began = time.time()
    while time.time() - began < DEADLINE:  # the held connections end on the server's side
        try:
            with urllib.request.urlopen(run.url("/api/state"), timeout=DEADLINE) as r:
                if r.status == 200:
                    break
        except urllib.error.HTTPError:
            time.sleep(0.2)
    run.still_answers("too many connections")

    request = urllib.request.Request(run.url("/api/control?do=stop"), data=b"", method="POST")
    check(urllib.request.urlopen(request, timeout=DEADLINE).status == 200, "stop is accepted")
    try:
        code = run.process.wait(timeout=DEADLINE)
    except subprocess.TimeoutExpired:
        code = None
    check(code == 130, f"the run stops as Ctrl-C stops it (exit {code})")


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    run = Run(os.path.abspath(sys.argv[1]))
    try:
        cases(run)
    except Exception as e:  # a broken server fails the suite, with what broke
        check(False, f"{type(e).__name__}: {e}")
    finally:
        run.kill()
    print(f"monitor_http: {'FAILED' if FAILURES else 'passed'} ({len(FAILURES)} failures)")
    return 1 if FAILURES else 0


if __name__ == "__main__":
    sys.exit(main())
