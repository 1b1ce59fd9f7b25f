#!/usr/bin/env python3
"""Bounded inputs: what a user names on the command line or sends to the
language server cannot hang a tool or fill its memory.

usage: bounded_inputs.py MARIE

- Files read whole (a hallway map, a `.world` file, a source for `fmt`, a
  trace for `graph`, a shard for `experiment merge`): /dev/zero, a FIFO and
  a file over the limit are each refused with a message that says so, within
  a deadline, never by growing or blocking (docs/worlds.md, docs/reference.md).
- Numeric options of every subcommand: NaN, infinity, a sign, an exponent,
  an overflow or a value out of range is a usage error (exit 2) that names
  the option (docs/runtime.md, "The run").
- `-I DIR` and `--library FILE` work before the file in every subcommand
  that takes them, and may be repeated.
- `marie lsp`: a notification of millions of empty arrays, a message nested
  too deeply and one over the size limit are refused with an error reply in
  the project's words while the server's memory stays bounded, and the
  server still answers the next request; no reply carries the JSON
  library's text (docs/lsp.md, "Limits").

Each subprocess has a deadline: a hang fails its check instead of blocking.
"""
import json
import os
import re
import select
import signal
import subprocess
import sys
import tempfile
import threading
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PLAN = os.path.join(ROOT, "examples", "quickstart", "delivery.plan")
HALLWAY_PLAN = os.path.join(ROOT, "examples", "hallway", "hallway.plan")
DEADLINE = 60  # seconds for a command that must end at all; generous for loaded machines

failures = []
passes = 0


def check(name, ok, detail=""):
    global passes
    if ok:
        passes += 1
        print(f"PASS {name}")
    else:
        failures.append(name)
        print(f"FAIL {name}: {detail}")


def run(marie, args, timeout=DEADLINE, **kwargs):
    """Runs marie; returns (exit status, stderr), exit None when it did not end in time."""
    try:
        proc = subprocess.run([marie] + args, capture_output=True, text=True, errors="replace",
                              timeout=timeout, stdin=subprocess.DEVNULL, **kwargs)
    except subprocess.TimeoutExpired:
        return None, f"no end within {timeout} s"
    return proc.returncode, proc.stderr


def sparse_file(path, size):
    """A file of `size` bytes that costs no disk: the size check must not read it."""
    with open(path, "wb") as f:
        f.truncate(size)
    return path


# --- files read whole -------------------------------------------------------

def file_cases(marie, tmp):
    fifo = os.path.join(tmp, "map.fifo")
    os.mkfifo(fifo)
    zero_world = os.path.join(tmp, "zero.world")
    os.symlink("/dev/zero", zero_world)
    fifo_world = os.path.join(tmp, "fifo.world")
    os.mkfifo(fifo_world)
    big_map = sparse_file(os.path.join(tmp, "big.map"), (64 << 20) + 1)

    # The hallway map, for run and experiment.
    for command in (["run", HALLWAY_PLAN, "--quiet"],
                    ["experiment", HALLWAY_PLAN, "--trials", "1", "--jobs", "1"]):
        for spec, what in (("/dev/zero", "is not a regular file"),
                           (fifo, "is not a regular file"),
                           (big_map, "is larger than the limit of 64 MB")):
            status, err = run(marie, command + ["--world", "hallway:" + spec])
            check(f"{command[0]} --world hallway:{os.path.basename(spec)} is refused: {what}",
                  status not in (None, 0) and status > 0 and what in err
                  and "bad_alloc" not in err, f"exit {status}: {err[-300:]}")

    # A .world file that is a device or a FIFO, for check and run.
    for world in (zero_world, fifo_world):
        name = os.path.basename(world)
        status, err = run(marie, ["check", PLAN, world])
        check(f"check PLAN {name} is refused as not a regular file",
              status == 1 and "not a regular file" in err, f"exit {status}: {err[-300:]}")
        status, err = run(marie, ["run", PLAN, "--world", world, "--quiet"])
        check(f"run --world {name} is refused as not a regular file",
              status not in (None, 0) and status > 0 and "not a regular file" in err,
              f"exit {status}: {err[-300:]}")

    # A source over the limit is refused from its size, before it is read.
    big_world = sparse_file(os.path.join(tmp, "big.world"), (64 << 20) + 1)
    status, err = run(marie, ["check", PLAN, big_world])
    check("check PLAN a .world over 64 MB is file_too_large (E0002)",
          status == 1 and "E0002" in err, f"exit {status}: {err[-300:]}")

    # fmt reads sources whole; a FIFO named .plan must not block it.
    fifo_plan = os.path.join(tmp, "fifo.plan")
    os.mkfifo(fifo_plan)
    status, err = run(marie, ["fmt", "--check", fifo_plan])
    check("fmt --check on a FIFO is refused as not a regular file",
          status not in (None, 0) and "not a regular file" in err, f"exit {status}: {err[-300:]}")
    status, err = run(marie, ["fmt", "--check", "/dev/zero"])
    check("fmt --check /dev/zero is refused as not a regular file",
          status not in (None, 0) and "not a regular file" in err, f"exit {status}: {err[-300:]}")

    # graph --trace and experiment merge read their inputs whole too.
    fifo_trace = os.path.join(tmp, "trace.fifo")
    os.mkfifo(fifo_trace)
    status, err = run(marie, ["graph", PLAN, "--trace", fifo_trace,
                              "-o", os.path.join(tmp, "g.dot")])
    check("graph --trace FIFO is refused as not a regular file",
          status not in (None, 0) and "not a regular file" in err, f"exit {status}: {err[-300:]}")
    for shard in ("/dev/zero", fifo_trace):
        status, err = run(marie, ["experiment", "merge", shard])
        check(f"experiment merge {os.path.basename(shard)} is refused as not a regular file",
              status == 2 and "not a regular file" in err, f"exit {status}: {err[-300:]}")


# --- numeric options --------------------------------------------------------

NOT_NUMBERS = ["nan", "inf", "-inf", "1e300", "0x10", "-1", "+5", " 7"]
OVERFLOW = "99999999999999999999999"


def option_cases(marie, tmp):
    plan = ["run", PLAN, "--quiet"]
    experiment = ["experiment", PLAN, "--trials", "1", "--jobs", "1"]
    cases = [
        # (command, option, bad values)
        (plan, "--seed", NOT_NUMBERS + [OVERFLOW, "18446744073709551616"]),
        (plan, "--tick", NOT_NUMBERS + ["0", "1e3", "1e400ms", "99999999999s", "5 parsecs"]),
        (plan, "--max-time", NOT_NUMBERS + ["1e3", "1e400", "99999999999999min"]),
        (plan, "--max-replans", NOT_NUMBERS + [OVERFLOW, "2147483648", "1.5"]),
        (plan, "--world-timeout", NOT_NUMBERS + ["0", "0.0004", "1e300", "86401", OVERFLOW]),
        (experiment, "--trials", NOT_NUMBERS + ["0", OVERFLOW, "1000000001"]),
        (experiment, "--jobs", NOT_NUMBERS + ["0", "4294967297", "100000"]),
        (experiment, "--seed", NOT_NUMBERS + [OVERFLOW]),
        (experiment, "--max-time", NOT_NUMBERS + ["0", "1e400"]),
        (experiment, "--tick", NOT_NUMBERS + ["0", "1e400"]),
        (experiment, "--max-replans", NOT_NUMBERS + [OVERFLOW]),
        (experiment, "--shard", ["0/4", "5/4", "-1/4", "1/0", "1/4294967297000",
                                 "1/" + OVERFLOW, "+1/2", " 1/2", "1/2/3", "nan/inf"]),
        (["planner", "serve", PLAN], "--port", NOT_NUMBERS + ["65536", "99999", OVERFLOW, "8e3"]),
        (["planner", "serve", PLAN, "--port", "0"], "--seed", NOT_NUMBERS + [OVERFLOW]),
    ]
    for command, option, values in cases:
        name = " ".join(command[:2] if command[0] == "planner" else command[:1])
        # The option under test given once: a second one would be refused
        # for being given twice, whatever its value.
        if option in command:
            at = command.index(option)
            command = command[:at] + command[at + 2:]
        wrong = []
        for value in values:
            # `--option=value`, so that a value starting with `-` is a value.
            status, err = run(marie, command + [f"{option}={value}"], timeout=20)
            if status != 2 or option not in err or "expects" not in err:
                wrong.append(f"`{value}`: exit {status} {err.strip()[-160:]!r}")
        check(f"{name} {option} refuses {len(values)} non-numbers, overflows and out-of-range values",
              not wrong, "; ".join(wrong))

    # The message says what is expected and what was found.
    status, err = run(marie, plan + ["--world-timeout", "nan"])
    check("run --world-timeout nan says what it expects",
          status == 2 and "expects a number of seconds" in err and "`nan`" in err, err[-300:])

    # Values in range still work, at their bounds too.
    status, err = run(marie, plan + ["--seed", "18446744073709551615", "--tick", "0.5s",
                                     "--max-time", "2min", "--max-replans", "0",
                                     "--world-timeout", "0.5"])
    check("run accepts in-range values at the bounds", status in (0, 1), f"exit {status}: {err[-300:]}")
    status, err = run(marie, experiment + ["--shard", "1/1", "--seed", "007", "--format", "json"])
    check("experiment accepts --shard 1/1 and a seed with leading zeros (read as decimal)",
          status == 0, f"exit {status}: {err[-300:]}")


# --- -I and --library before the file ---------------------------------------

def include_cases(marie, tmp):
    lib = os.path.join(tmp, "lib")
    other = os.path.join(tmp, "other")
    os.makedirs(lib)
    os.makedirs(other)
    with open(os.path.join(lib, "ops.macro"), "w", encoding="utf-8") as f:
        f.write("flags { done }\noperation work();\n")
    with open(os.path.join(other, "extra.macro"), "w", encoding="utf-8") as f:
        f.write('import "ops.macro";\nmacro redo { initial: !done; final: done;\n'
                '  simple work() { turn_on: done; } }\n')
    main = os.path.join(tmp, "main.plan")
    with open(main, "w", encoding="utf-8") as f:
        f.write('import "ops.macro";\nmission m {\n  simple work() { turn_on: done; }\n}\n')
    before = ["-I", other, "-I", lib, "--library", os.path.join(other, "extra.macro")]
    cases = [
        ("check", ["check"] + before + [main, "--werror"]),
        ("compile", ["compile"] + before + [main, "--emit", "ir", "-o", os.path.join(tmp, "m.json")]),
        ("run", ["run"] + before + [main, "--quiet"]),
        ("experiment", ["experiment"] + before + [main, "--trials", "1", "--jobs", "1"]),
        ("graph", ["graph"] + before + [main, "-o", os.path.join(tmp, "m.dot")]),
    ]
    for name, args in cases:
        status, err = run(marie, args)
        check(f"{name}: -I DIR -I DIR --library FILE before the file", status == 0,
              f"exit {status}: {err[-300:]}")
        # and -I=DIR, and the option after the file, as before
        after = [args[0]] + [a for a in args[1:] if a not in before] + [f"--include={lib}"]
        status, err = run(marie, after)
        check(f"{name}: --include=DIR after the file", status == 0, f"exit {status}: {err[-300:]}")

    server = subprocess.Popen([marie, "planner", "serve", "-I", lib, main, "--port", "0"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        ready, _, _ = select.select([server.stdout], [], [], DEADLINE)
        banner = server.stdout.readline() if ready else ""
        check("planner serve: -I DIR before the plan", " on 127.0.0.1:" in banner,
              repr(banner) + (server.stderr.read() if server.poll() is not None else ""))
    finally:
        if server.poll() is None:
            server.send_signal(signal.SIGINT)
        try:
            server.wait(timeout=20)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait()


# --- the language server ----------------------------------------------------

class LspServer:
    """`marie lsp` on pipes, with framed messages and a deadline on every read."""

    def __init__(self, marie):
        self.proc = subprocess.Popen([marie, "lsp"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE)
        self.buffer = b""
        self.peak_rss_kb = 0

    def send_raw(self, data):
        """Writes `data`; a server that has died shows as the replies that never come."""
        try:
            self.proc.stdin.write(data)
            self.proc.stdin.flush()
        except (BrokenPipeError, OSError):
            pass

    def send(self, message):
        body = json.dumps(message).encode()
        self.send_raw(b"Content-Length: %d\r\n\r\n" % len(body) + body)

    def sample_rss(self):
        """The peak resident memory of the server so far, from /proc (kB)."""
        try:
            with open(f"/proc/{self.proc.pid}/status", encoding="ascii") as f:
                for line in f:
                    if line.startswith("VmHWM:"):
                        self.peak_rss_kb = max(self.peak_rss_kb, int(line.split()[1]))
        except OSError:
            pass
        return self.peak_rss_kb

    def receive(self, timeout=DEADLINE):
        """The next message, or None when none comes within `timeout` seconds."""
        end = time.monotonic() + timeout
        while True:
            match = re.match(rb"Content-Length: (\d+)\r\n\r\n", self.buffer)
            if match and len(self.buffer) >= match.end() + int(match.group(1)):
                size = int(match.group(1))
                body = self.buffer[match.end():match.end() + size]
                self.buffer = self.buffer[match.end() + size:]
                return json.loads(body)
            left = end - time.monotonic()
            if left <= 0:
                return None
            ready, _, _ = select.select([self.proc.stdout], [], [], min(left, 0.2))
            self.sample_rss()
            if ready:
                chunk = os.read(self.proc.stdout.fileno(), 65536)
                if not chunk:
                    return None
                self.buffer += chunk

    def receive_reply(self, request_id, timeout=DEADLINE):
        """The reply to `request_id`, skipping notifications; None past the deadline."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            message = self.receive(end - time.monotonic())
            if message is None:
                return None
            if message.get("id") == request_id:
                return message
        return None

    def receive_error(self, timeout=DEADLINE):
        """The next error reply with a null id (a refused message)."""
        return self.receive_reply(None, timeout)

    def close(self):
        try:
            self.send({"jsonrpc": "2.0", "id": 999, "method": "shutdown"})
            self.send({"jsonrpc": "2.0", "method": "exit"})
            self.proc.stdin.close()
        except (BrokenPipeError, OSError):
            pass
        try:
            self.proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        return self.proc.stderr.read().decode("utf-8", errors="replace")


def writer_thread(server, data):
    """Writes a large message from a thread, so that the test can read meanwhile."""
    thread = threading.Thread(target=server.send_raw, args=(data,), daemon=True)
    thread.start()
    return thread


LIBRARY_TEXT = re.compile(r"json\.exception|parse_error\.|type_error\.|out_of_range\.|\[json")
# Peak resident memory allowed for the server through the hostile messages:
# generous (sanitizer builds use several times the memory of a plain build),
# and far below the gigabytes the messages cost without limits.
RSS_LIMIT_KB = 600 * 1024


def lsp_cases(marie, tmp):
    server = LspServer(marie)
    try:
        server.send({"jsonrpc": "2.0", "id": 1, "method": "initialize",
                     "params": {"processId": None, "rootUri": None, "capabilities": {}}})
        reply = server.receive_reply(1)
        check("lsp: initialize answers", reply is not None and "result" in reply, repr(reply))
        server.send({"jsonrpc": "2.0", "method": "initialized", "params": {}})

        # 15 MB of empty arrays: below the size limit, 5 million values.
        count = 5_000_000
        body = b'{"jsonrpc":"2.0","method":"$/noise","params":{"a":[' + b"[]," * (count - 1) + b"[]]}}"
        started = time.monotonic()
        thread = writer_thread(server, b"Content-Length: %d\r\n\r\n" % len(body) + body)
        refused = server.receive_error()
        thread.join(DEADLINE)
        elapsed = time.monotonic() - started
        check("lsp: a notification of 5 million empty arrays gets an invalid-request error (-32600)",
              refused is not None and refused.get("error", {}).get("code") == -32600
              and "more than 100000 JSON values" in refused["error"].get("message", ""),
              repr(refused)[:300])
        print(f"     ({len(body) >> 20} MB refused in {elapsed:.1f} s, peak RSS "
              f"{server.sample_rss() >> 10} MB)")

        # Nested 100,000 deep.
        depth = 100_000
        body = b'{"jsonrpc":"2.0","method":"$/noise","params":{"a":' + b"[" * depth + b"]" * depth + b"}}"
        server.send_raw(b"Content-Length: %d\r\n\r\n" % len(body) + body)
        refused = server.receive_error()
        check("lsp: a message nested 100000 deep gets an invalid-request error (-32600)",
              refused is not None and refused.get("error", {}).get("code") == -32600
              and "nested deeper than 64 levels" in refused["error"].get("message", ""),
              repr(refused)[:300])

        # 57 MB, over the size limit: skipped as it arrives, never held whole.
        size = 57 << 20
        body = b'{"jsonrpc":"2.0","method":"$/noise","params":{"a":[' + b"[]," * ((size - 60) // 3) + b"[]]}}"
        thread = writer_thread(server, b"Content-Length: %d\r\n\r\n" % len(body) + body)
        refused = server.receive_error()
        thread.join(DEADLINE)
        check("lsp: a 57 MB message is refused by its Content-Length (-32600, the limit named)",
              refused is not None and refused.get("error", {}).get("code") == -32600
              and "more than the limit of 16 MB" in refused["error"].get("message", ""),
              repr(refused)[:300])

        peak = server.sample_rss()
        check(f"lsp: peak memory stays under {RSS_LIMIT_KB >> 10} MB through the hostile messages",
              0 < peak < RSS_LIMIT_KB, f"peak RSS {peak >> 10} MB")

        # The server still answers, and a parameter of the wrong type is told
        # in the project's words.
        uri = "file://" + os.path.join(tmp, "doc.plan")
        server.send({"jsonrpc": "2.0", "method": "textDocument/didOpen",
                     "params": {"textDocument": {"uri": uri, "languageId": "marie", "version": 1,
                                                 "text": "flags { done }\n"}}})
        server.send({"jsonrpc": "2.0", "id": 2, "method": "textDocument/documentSymbol",
                     "params": {"textDocument": {"uri": uri}}})
        reply = server.receive_reply(2)
        check("lsp: the server answers a valid request after the refused ones",
              reply is not None and isinstance(reply.get("result"), list), repr(reply)[:300])
        odd_requests = [
            ("textDocument/references", {"textDocument": {"uri": uri},
                                         "position": {"line": 0, "character": 9},
                                         "context": {"includeDeclaration": "yes"}}),
            ("textDocument/hover", {"textDocument": {"uri": uri},
                                    "position": {"line": "zero", "character": 1}}),
            ("textDocument/hover", {"textDocument": {"uri": 7}, "position": {}}),
            ("textDocument/codeAction", {"textDocument": {"uri": uri}, "range": [1, 2]}),
        ]
        leaks = []
        for offset, (method, params) in enumerate(odd_requests):
            request_id = 10 + offset
            server.send({"jsonrpc": "2.0", "id": request_id, "method": method, "params": params})
            reply = server.receive_reply(request_id)
            text = json.dumps(reply)
            if reply is None or "error" not in reply or LIBRARY_TEXT.search(text):
                leaks.append(f"{method}: {text[:200]}")
        check("lsp: replies to parameters of the wrong type are errors without the JSON library's text",
              not leaks, "; ".join(leaks))
    finally:
        log = server.close()
    check("lsp: the log names the refusals", "refused" in log and "16 MB" in log, log[-500:])


def main():
    if len(sys.argv) != 2:
        print("usage: bounded_inputs.py MARIE", file=sys.stderr)
        return 2
    marie = os.path.abspath(sys.argv[1])
    with tempfile.TemporaryDirectory(prefix="marie-bounded-") as tmp:
        for cases in (file_cases, option_cases, include_cases, lsp_cases):
            folder = os.path.join(tmp, cases.__name__)
            os.makedirs(folder)
            cases(marie, folder)
    print(f"{passes} passed, {len(failures)} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
