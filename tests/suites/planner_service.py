#!/usr/bin/env python3
"""The planner service and its client under hostile peers (docs/runtime.md,
"The planner service").

Server side: `marie planner serve` on a free loopback port gets random bytes,
invalid UTF-8, an over-long line, a wrong protocol version, slow clients (one
byte a second), clients that never read their answers, 500 clients at once and
one client too many; a valid client is answered promptly throughout, and
SIGTERM ends the server while a client that never reads is connected.

Client side: `marie run --planner remote:HOST:PORT` against a fake server
written here, whose answers name an unknown macro, a macro that is not allowed
now, a name that is not UTF-8, or an error: every run ends with a `mission`
event and a valid trace, the note says what the server did, and the local
fallback makes the mission succeed as the local planner does. The answers
carry the planner's explanation to the client's trace; an answer without one
(an older server) still works. A plan with a
`macros:` list run against a real server gets only listed macros from it."""
import json
import os
import random
import re
import select
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

marie = os.path.abspath(sys.argv[1])
root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
plan = os.path.join(root, "examples", "quickstart", "delivery.plan")
world = os.path.join(root, "examples", "quickstart", "delivery.world")
results = []

REQUEST = (b'{"version":1,"status":["localized"],"goals":["route_planned"],'
           b'"during":[],"excluded":[]}\n')
# Generous: an answer takes microseconds; this only says "without waiting for the others".
PROMPT_S = 3.0


def check(name, ok, detail=""):
    results.append(ok)
    print(("ok   " if ok else "FAIL ") + name + ("" if ok else f": {detail}"))


def start_server(*extra, served=None):
    proc = subprocess.Popen([marie, "planner", "serve", served or plan, "--port", "0", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    ready, _, _ = select.select([proc.stdout], [], [], 30)
    banner = proc.stdout.readline() if ready else ""
    found = re.search(r"127\.0\.0\.1:(\d+)", banner)
    if not found:
        proc.kill()
        proc.wait()
        raise RuntimeError(f"planner serve did not start: {banner!r} {proc.stderr.read()!r}")
    return proc, int(found.group(1))


def stop_server(proc):
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.returncode


def read_line(sock, timeout):
    """The first line the server sends, or None when none comes in time or it closes."""
    sock.settimeout(timeout)
    data = b""
    deadline = time.monotonic() + timeout
    try:
        while b"\n" not in data:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            sock.settimeout(left)
            chunk = sock.recv(4096)
            if not chunk:
                return None
            data += chunk
    except (socket.timeout, ConnectionError):
        return None
    return data.split(b"\n", 1)[0]


def ask(port, payload=REQUEST, timeout=PROMPT_S):
    """Sends `payload` on a new connection; the first answer line, decoded, or None."""
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=timeout) as sock:
            sock.sendall(payload)
            line = read_line(sock, timeout)
    except OSError:
        return None
    if line is None:
        return None
    try:
        return json.loads(line.decode("utf-8"))
    except (UnicodeDecodeError, ValueError):
        return {"unreadable": repr(line)}


def answered(answer):
    return isinstance(answer, dict) and answer.get("macro") == "replan_route"


def error_of(answer):
    return answer.get("error", "") if isinstance(answer, dict) else ""


def own_words(text):
    return text != "" and "json.exception" not in text and "parse_error" not in text


def closed_by_server(sock, timeout):
    """Whether the server closes (or resets) `sock` within `timeout`, reading what it sends."""
    sock.settimeout(0.5)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            if sock.recv(65536) == b"":
                return True
        except socket.timeout:
            continue
        except ConnectionError:
            return True
    return False


def with_server(group, checks, *extra):
    """Runs `checks(port, proc)` against a server of its own, which must stop cleanly."""
    proc, port = start_server("--client-timeout", "2", *extra)
    try:
        checks(port, proc)
    except (OSError, ValueError) as error:
        check(f"{group}: the checks run to their end", False, repr(error))
    finally:
        code = stop_server(proc)
    check(f"{group}: the server stops on SIGTERM with status 0", code == 0, f"exit {code}")


def garbage_checks(port, proc):
    check("a valid request is answered", answered(ask(port)), repr(ask(port)))

    # Random bytes, with and without newlines: error lines, and the server lives on.
    rng = random.Random(17)
    errors_ok = True
    for i in range(20):
        blob = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 3000)))
        with socket.create_connection(("127.0.0.1", port), timeout=5) as sock:
            sock.sendall(blob + b"\n")
            line = read_line(sock, 5)
        if line is not None:
            errors_ok = errors_ok and own_words(error_of(json.loads(line.decode("utf-8"))))
    check("random bytes get error replies in the project's own words", errors_ok)
    check("the server survives random bytes", proc.poll() is None and answered(ask(port)))

    reply = ask(port, b'{"version":1,"status":["\xff\xfe"],"goals":[]}\n')
    check("invalid UTF-8 gets an error reply in the project's own words",
          "UTF-8" in error_of(reply) and own_words(error_of(reply)), repr(reply))
    check("the server survives invalid UTF-8", proc.poll() is None and answered(ask(port)))

    reply = ask(port, b"not json\n")
    check("a line that is not JSON gets an error without library text",
          own_words(error_of(reply)) and "JSON" in error_of(reply), repr(reply))
    reply = ask(port, b"[" * 5000 + b"]" * 5000 + b"\n")
    check("deep nesting gets an error reply", "nests" in error_of(reply), repr(reply))
    reply = ask(port, b'{"version":1,"status":"localized","goals":[]}\n')
    check("a field of the wrong type gets an error naming it",
          "`status`" in error_of(reply) and own_words(error_of(reply)), repr(reply))


def long_line_checks(port, proc):
    with socket.create_connection(("127.0.0.1", port), timeout=5) as sock:
        try:
            sock.sendall(b"x" * 200_000)
        except OSError:
            pass
        line = read_line(sock, 5)
        closed = closed_by_server(sock, 5)
    reply = json.loads(line) if line else {}
    check("an over-long line gets an error naming the limit, then the connection closes",
          "65536 bytes" in error_of(reply) and closed, repr(line))
    check("the server survives an over-long line", proc.poll() is None and answered(ask(port)))


def version_checks(port, proc):
    reply = ask(port, b'{"version":2,"status":["localized"],"goals":["route_planned"],"during":[],'
                     b'"excluded":[]}\n')
    check("an unknown protocol version gets an error naming both versions",
          "version" in error_of(reply) and "2" in error_of(reply) and "1" in error_of(reply),
          repr(reply))
    reply = ask(port, b'{"status":["localized"],"goals":["route_planned"],"during":[],"excluded":[]}\n')
    check("a request without a version gets an error", "version" in error_of(reply), repr(reply))
    check("a request of version 1, as clients send it, is answered", answered(ask(port)))


def explanation_checks(port, proc):
    reply = ask(port)
    check("an answer names the candidates and the goal the macro is for",
          answered(reply) and reply.get("candidates") == ["replan_route"]
          and reply.get("for") == "route_planned" and "from" not in reply, repr(reply))
    reply = ask(port, b'{"version":1,"status":["localized","route_planned"],"goals":["delivered"]}\n')
    check("a regression answer names the precondition and whose it is",
          isinstance(reply, dict) and reply.get("macro") == "drive_rest"
          and reply.get("step") == "regression" and reply.get("candidates") == ["drive_rest"]
          and reply.get("for") == "at_room" and reply.get("from") == "hand_over_parcel",
          repr(reply))
    reply = ask(port, b'{"version":1,"status":[],"goals":["delivered"]}\n')
    check("an answer without a macro says what blocked the achievers",
          reply == {"version": 1, "macro": None,
                    "blocked": [{"macro": "hand_over_parcel", "unmet": ["at_room"]}]},
          repr(reply))


def open_mute_client(port, requests):
    """A client that sends many requests and never reads an answer."""
    sock = socket.create_connection(("127.0.0.1", port), timeout=5)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    sock.setblocking(False)
    try:
        for _ in range(requests):
            sock.send(REQUEST)
    except BlockingIOError:
        pass
    return sock


def slow_client_checks(port, proc):
    stop_slow = threading.Event()
    slow = [socket.create_connection(("127.0.0.1", port), timeout=5) for _ in range(3)]

    def drip(sock):
        for byte in REQUEST:
            if stop_slow.is_set():
                return
            try:
                sock.send(bytes([byte]))
            except OSError:
                return
            stop_slow.wait(1.0)

    for s in slow:
        threading.Thread(target=drip, args=(s,), daemon=True).start()
    mute = [open_mute_client(port, 2000) for _ in range(3)]
    try:
        time.sleep(0.5)
        prompt = all(answered(ask(port, timeout=PROMPT_S)) for _ in range(5))
        check("valid clients are answered promptly while slow and non-reading clients are held "
              "open", prompt)
        check("a slow client is dropped when its read deadline passes",
              all(closed_by_server(s, 10) for s in slow))
        check("a client that does not read is dropped when its write deadline passes",
              all(closed_by_server(s, 10) for s in mute))
        check("the server serves on after dropping them", answered(ask(port)))
    finally:
        stop_slow.set()
        for s in slow + mute:
            s.close()


def many_client_checks(port, proc):
    # 500 clients at once: each connects and sends, then all answers are read.
    clients = []
    try:
        for _ in range(500):
            sock = socket.create_connection(("127.0.0.1", port), timeout=30)
            sock.sendall(REQUEST)
            clients.append(sock)
        waiting = {s.fileno(): s for s in clients}
        buffers = {fd: b"" for fd in waiting}
        good = 0
        deadline = time.monotonic() + 60
        while waiting and time.monotonic() < deadline:
            ready, _, _ = select.select(list(waiting.values()), [], [], 1)
            for sock in ready:
                fd = sock.fileno()
                try:
                    chunk = sock.recv(4096)
                except ConnectionError:
                    chunk = b""
                buffers[fd] += chunk
                if b"\n" in buffers[fd] or not chunk:
                    del waiting[fd]
                    try:
                        good += answered(json.loads(buffers[fd].split(b"\n", 1)[0]))
                    except ValueError:
                        pass
        check("500 simultaneous clients all get their answers", good == 500,
              f"{good} of 500 answered")
    finally:
        for s in clients:
            s.close()


def server_checks():
    with_server("garbage", garbage_checks)
    with_server("an over-long line", long_line_checks)
    with_server("protocol versions", version_checks)
    with_server("explanations", explanation_checks)
    with_server("slow clients", slow_client_checks)
    with_server("500 clients", many_client_checks)


def limit_and_stop_checks():
    proc, port = start_server("--max-connections", "3")
    try:
        held = [socket.create_connection(("127.0.0.1", port), timeout=5) for _ in range(3)]
        time.sleep(0.3)
        reply = ask(port)
        check("a connection beyond --max-connections is refused with a clear error line",
              "limit of 3 connections" in error_of(reply), repr(reply))
        held.pop().close()
        time.sleep(0.3)
        check("a connection is served again once one closes", answered(ask(port)))

        # A client that never reads, with the server's answers piling up.
        held.pop().close()
        mute = open_mute_client(port, 20000)
        time.sleep(0.3)
        start = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            pass
        took = time.monotonic() - start
        check("SIGTERM ends the server promptly while a non-reading client is connected",
              proc.poll() == 0, f"still running after {took:.1f} s" if proc.poll() is None
              else f"exit {proc.returncode}")
        mute.close()
        for s in held:
            s.close()
    finally:
        stop_server(proc)

    proc = subprocess.run([marie, "planner", "serve", plan, "--max-connections", "0"],
                          capture_output=True, text=True, timeout=30)
    check("--max-connections 0 is a usage error", proc.returncode == 2, proc.stderr)
    proc = subprocess.run([marie, "planner", "serve", plan, "--client-timeout", "nan"],
                          capture_output=True, text=True, timeout=30)
    check("--client-timeout nan is a usage error", proc.returncode == 2, proc.stderr)


class FakeServer:
    """Answers every request line with `answer` (bytes, without the newline)."""

    def __init__(self, answer):
        self.answer = answer
        self.listener = socket.socket()
        self.listener.bind(("127.0.0.1", 0))
        self.listener.listen(64)
        self.port = self.listener.getsockname()[1]
        self.requests = 0
        self.thread = threading.Thread(target=self.serve, daemon=True)
        self.thread.start()

    def serve(self):
        while True:
            try:
                conn, _ = self.listener.accept()
            except OSError:
                return
            with conn:
                conn.settimeout(5)
                data = b""
                try:
                    while b"\n" not in data:
                        chunk = conn.recv(4096)
                        if not chunk:
                            break
                        data += chunk
                    self.requests += 1
                    conn.sendall(self.answer + b"\n")
                except OSError:
                    pass

    def close(self):
        self.listener.close()


def client_checks(tmp):
    cases = [
        ("an unknown macro", b'{"version":1,"macro":"teleport","step":"goal"}',
         "named `teleport`, which is not a macro of the plan"),
        ("a macro whose initial does not hold", b'{"version":1,"macro":"hand_over_parcel"}',
         "named `hand_over_parcel`, whose initial `at_room` does not hold"),
        ("a macro whose final already holds", b'{"version":1,"macro":"let_pass"}',
         "named `let_pass`, whose final already holds"),
        ("a macro name that is not UTF-8", b'{"version":1,"macro":"\xff\xfeevil"}',
         "not valid UTF-8: `{\"version\":1,\"macro\":\"\\xFF\\xFEevil\"}`"),
        ("an error reply", b'{"version":1,"error":"planner on fire \\u001b[31m"}',
         "answered with an error: planner on fire \\x1B[31m"),
        ("a line that is not JSON", b"HTTP/1.1 400 Bad Request",
         "answered with a line that is not JSON"),
    ]
    for what, answer, note in cases:
        server = FakeServer(answer)
        trace = os.path.join(tmp, "fake.jsonl")
        strategy = f"remote:127.0.0.1:{server.port}"
        try:
            proc = subprocess.run([marie, "run", plan, "--world", world, "--planner", strategy,
                                   "--trace", trace], capture_output=True, timeout=60)
        finally:
            server.close()
        try:
            raw = open(trace, "rb").read()
            events = [json.loads(line) for line in raw.decode("utf-8").splitlines()]
            valid = True
        except (OSError, UnicodeDecodeError, ValueError) as error:
            events, valid = [], False
            print("     trace:", error)
        replans = [e for e in events if e["event"] == "replan"]
        # The first replan (status `localized`) is one the server answers wrong;
        # later ones may be answered right (hand_over_parcel once at_room holds).
        fallbacks = [e for e in replans if e.get("strategy") == "marie2001"]
        notes = [e.get("note", "") for e in fallbacks]
        last = events[-1] if events else {}
        check(f"remote answer with {what}: the run ends with a mission event and a valid trace",
              valid and last.get("event") == "mission", f"exit {proc.returncode}, last {last}")
        check(f"remote answer with {what}: the fallback makes the mission succeed",
              proc.returncode == 0 and last.get("outcome") == "success"
              and replans != [] and replans[0] in fallbacks,
              f"exit {proc.returncode}, {len(replans)} replans")
        check(f"remote answer with {what}: the note says what the server did",
              notes != [] and all(n.startswith(f"{strategy} ") and note in n
                                  and n.endswith("; chose locally with marie2001") for n in notes),
              repr(notes[:1]))
        shown = proc.stdout.decode("utf-8", "replace") + proc.stderr.decode("utf-8", "replace")
        check(f"remote answer with {what}: no raw control character reaches the terminal",
              not any(ord(c) < 32 and c not in "\n\t" for c in shown), repr(shown[:200]))

    # When the local fallback finds no macro either, the note is on the failure.
    lone = os.path.join(tmp, "lone.plan")
    with open(lone, "w") as f:
        f.write("flags { ready, done }\noperation go();\n"
                "macro finish { initial: ready; final: done; simple go() { turn_on: done; } }\n"
                "mission m { final: done; simple go(); }\n")
    server = FakeServer(b'{"version":1,"error":"out of service"}')
    trace = os.path.join(tmp, "lone.jsonl")
    strategy = f"remote:127.0.0.1:{server.port}"
    try:
        proc = subprocess.run([marie, "run", lone, "--planner", strategy, "--trace", trace,
                               "--quiet"], capture_output=True, timeout=60)
    finally:
        server.close()
    events = [json.loads(line) for line in open(trace, encoding="utf-8")]
    failed = [e for e in events if e["event"] == "replan_failed"]
    check("a remote error with no local macro either: the failure's note says so",
          proc.returncode == 1 and failed != [] and failed[0].get("note") ==
          f"{strategy} answered with an error: out of service; marie2001 found no macro either",
          repr(failed[:1]))

    # The explanation reaches the trace through the client; an answer of an
    # older server, without one, still works and gives a replan without it.
    def remote_replans(strategy, name):
        trace = os.path.join(tmp, name)
        proc = subprocess.run([marie, "run", plan, "--world", world, "--planner", strategy,
                               "--trace", trace, "--quiet"], capture_output=True, timeout=60)
        events = [json.loads(line) for line in open(trace, encoding="utf-8")]
        return proc, [e for e in events if e["event"] == "replan"]

    def explained_run(port, proc):
        run, replans = remote_replans(f"remote:127.0.0.1:{port}", "explained.jsonl")
        check("a remote run's replan events carry the server's explanation",
              run.returncode == 0 and replans != []
              and all(e["step"] == "remote" and e.get("candidates") and e.get("remote_step")
                      for e in replans)
              and replans[0].get("candidates") == ["replan_route"]
              and replans[0].get("remote_step") == "random"
              and replans[1].get("for") == "at_room"
              and replans[1].get("from") == "hand_over_parcel"
              and replans[1].get("remote_step") == "regression", repr(replans[:2]))
    with_server("a client run with explanations", explained_run)

    server = FakeServer(b'{"version":1,"macro":"replan_route","step":"goal"}')
    try:
        run, replans = remote_replans(f"remote:127.0.0.1:{server.port}", "older.jsonl")
    finally:
        server.close()
    check("an older server's answer, without an explanation, still gives a replan",
          run.returncode == 0 and replans != [] and replans[0]["step"] == "remote"
          and "candidates" not in replans[0] and replans[0].get("remote_step") == "goal",
          repr(replans[:1]))

    for port in ["99999", "0", "http", "-1", ""]:
        proc = subprocess.run([marie, "run", plan, "--world", world,
                               "--planner", f"remote:127.0.0.1:{port}", "--quiet"],
                              capture_output=True, text=True, timeout=60)
        check(f"remote:127.0.0.1:{port} is a usage error naming the port range",
              proc.returncode == 2 and ("1 to 65535" in proc.stderr or "HOST:PORT" in proc.stderr),
              f"exit {proc.returncode}: {proc.stderr.strip()}")


def bound_checks(tmp):
    """A `macros:` list reaches the server as excluded macros: the server's `first` would
    otherwise choose `force_door`, the first achiever of `door_open` in library order."""
    bounded = os.path.join(root, "tests", "cases", "43_macros_bound_regress", "case.plan")
    proc, port = start_server("--planner", "first", served=bounded)
    try:
        trace = os.path.join(tmp, "bound.jsonl")
        run = subprocess.run([marie, "run", bounded, "--planner", f"remote:127.0.0.1:{port}",
                              "--quiet", "--trace", trace], capture_output=True, text=True,
                             timeout=60)
        with open(trace, encoding="utf-8") as f:
            replans = [(e["macro"], e["step"]) for e in map(json.loads, f) if e["event"] == "replan"]
        check("a macros: list bounds the remote planner's choice",
              run.returncode == 0 and replans == [("open_door", "remote"),
                                                  ("drive_through", "remote")],
              f"exit {run.returncode}, replans {replans}, stderr {run.stderr.strip()}")
    finally:
        stop_server(proc)


server_checks()
limit_and_stop_checks()
with tempfile.TemporaryDirectory() as tmp:
    client_checks(tmp)
    bound_checks(tmp)
print(f"{sum(results)} of {len(results)} checks passed")
sys.exit(0 if all(results) else 1)
