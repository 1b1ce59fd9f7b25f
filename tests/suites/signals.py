#!/usr/bin/env python3
"""Signals and the `exec:` world, end to end (docs/runtime.md, docs/world-protocol.md):
SIGTERM, SIGHUP, SIGINT and a second signal end `marie run` with a complete
trace, exit 128+N and no process of the world left, even one that ignores
end-of-input, `halt` or SIGTERM, or whose child called setsid(); `marie run
| head -1` ends quietly; a silent world does not delay a signal; `hello`
honours --world-timeout; a flooding world, a world killed by SIGSEGV and a
world writing escape sequences on stderr are reported in the project's words.

Each world is a small Python script written here; its command line carries a
marker token unique to the case, by which /proc is searched for leftovers."""
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import uuid

marie = os.path.abspath(sys.argv[1])
results = []


def check(name, ok, detail=""):
    results.append(ok)
    print(("ok   " if ok else "FAIL ") + name + ("" if ok else f": {detail}"))


WORLD = r'''
import json, os, signal, sys, time

options = set(sys.argv[2:])  # argv[1] is the marker
if "noterm" in options:
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
ticks = 0
beacon = False


def send(message):
    sys.stdout.write(json.dumps(message) + "\n")


def forever():
    while True:
        time.sleep(1)


for line in sys.stdin:
    request = json.loads(line)
    kind = request["type"]
    if kind == "hello":
        if "slowhello" in options:
            time.sleep(60)
        if "setsid" in options and os.fork() == 0:
            os.setsid()
            sys.stdin.close()
            os.close(1)
            forever()
        if "stderr" in options:
            sys.stderr.write("world says \x1b[31mred\x1b[0m\rback\x07\n")
            sys.stderr.flush()
        send({"type": "hello", "version": 1})
    elif kind == "tick":
        ticks += 1
        if ticks == 2 and "silent" in options:
            forever()
        if ticks == 2 and "segv" in options:
            sys.stdout.flush()
            os.kill(os.getpid(), signal.SIGSEGV)
        while ticks == 2 and "flood" in options:
            send({"type": "sensor", "flag": "beacon", "value": True})
        if "toggle" in options and ticks > 2:  # after the mission's start
            beacon = not beacon
            send({"type": "sensor", "flag": "beacon", "value": beacon})
    elif kind == "start":
        if "finish" in options:
            send({"type": "finished", "id": request["id"], "ok": True})
    elif kind == "halt":
        if "nohalt" in options:
            forever()
        send({"type": "done"})
        sys.stdout.flush()
        break
    send({"type": "done"})
    sys.stdout.flush()
if "noeof" in options or "nohalt" in options:
    forever()
'''

# `initial: !beacon` names the sensor, so that the plan compiles without a warning.
PLAN = """sensors { beacon }
operation crawl();
mission m {
  initial: !beacon;
  simple crawl();
}
"""


def marked_processes(marker):
    """Processes (not zombies) whose command line carries `marker`."""
    found = []
    for name in os.listdir("/proc"):
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/cmdline", "rb") as f:
                cmdline = f.read()
            with open(f"/proc/{name}/stat") as f:
                state = f.read().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if marker.encode() in cmdline and state != "Z":
            found.append(int(name))
    return found


def no_world_left(marker):
    # marie reaps its world before it exits; a process killed just then may
    # still be on its way out.
    deadline = time.time() + 2
    while marked_processes(marker) and time.time() < deadline:
        time.sleep(0.05)
    left = marked_processes(marker)
    for pid in left:
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
    return left


def stderr_of(proc):
    with open(proc.stderr_path, encoding="utf-8", errors="replace") as f:
        return f.read()


def read_trace(path):
    try:
        with open(path, encoding="utf-8") as f:
            return [json.loads(line) for line in f]
    except (OSError, ValueError):
        return []


def wait_for(condition, seconds):
    deadline = time.time() + seconds
    while time.time() < deadline:
        if condition():
            return True
        time.sleep(0.02)
    return False


def finish(proc, seconds):
    """The exit status, or None after killing a process that did not end."""
    try:
        proc.wait(timeout=seconds)
        return proc.returncode
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        return None


with tempfile.TemporaryDirectory() as tmp:
    world_script = os.path.join(tmp, "world.py")
    with open(world_script, "w") as f:
        f.write(WORLD)
    plan = os.path.join(tmp, "crawl.plan")
    with open(plan, "w") as f:
        f.write(PLAN)

    def world(marker, *options):
        return f"exec:python3 {world_script} {marker} " + " ".join(options)

    def start(name, options, extra=(), stdout=subprocess.DEVNULL, command="run"):
        marker = f"marie-signals-{name}-{uuid.uuid4().hex}"
        trace = os.path.join(tmp, name + ".jsonl")
        args = [marie, command, plan, "--world", world(marker, *options)]
        if command == "run":
            args += ["--realtime", "--trace", trace]
        # stderr goes to a file: a leftover world could hold a pipe open forever.
        proc = subprocess.Popen(args + list(extra), stdout=stdout,
                                stderr=open(os.path.join(tmp, name + ".stderr"), "wb"))
        proc.stderr_path = os.path.join(tmp, name + ".stderr")
        return proc, marker, trace

    def crawling(trace):
        return lambda: any(e.get("event") == "start" and e.get("node") == "m/crawl"
                           for e in read_trace(trace))

    # SIGTERM and SIGHUP end a run like Ctrl-C: the mission event names the
    # signal, the exit is 128+N, and the world goes even when it ignores the
    # end of its input (noeof) or has a child that left its group (setsid).
    for number, reason, options in [(signal.SIGTERM, "terminated", ["noeof"]),
                                    (signal.SIGHUP, "hangup", ["setsid"]),
                                    (signal.SIGINT, "interrupted", ["noeof", "setsid"])]:
        name = signal.Signals(number).name
        proc, marker, trace = start(name.lower(), options, ["--quiet"])
        began = wait_for(crawling(trace), 20)
        proc.send_signal(number)
        status = finish(proc, 20)
        stderr = stderr_of(proc)
        events = read_trace(trace)
        last = events[-1] if events else {}
        check(f"{name} while the world runs exits {128 + number}",
              began and status == 128 + number, f"exit {status}, stderr {stderr!r}")
        check(f"{name} leaves a trace ending in a mission event `{reason}`",
              last.get("event") == "mission" and last.get("reason") == reason
              and any(e.get("reason") == "aborted" for e in events), json.dumps(last))
        left = no_world_left(marker)
        check(f"{name} leaves no process of the world ({' '.join(options)})", not left,
              f"left {left}")

    # A silent world does not hold a signal up: the wait gives up at once
    # instead of running into the 10 s timeout (exit 3).
    proc, marker, trace = start("silent", ["silent"], ["--quiet"])
    wait_for(crawling(trace), 20)
    time.sleep(0.3)  # the world is now inside its silent answer
    sent = time.time()
    proc.send_signal(signal.SIGINT)
    status = finish(proc, 20)
    took = time.time() - sent
    events = read_trace(trace)
    check("Ctrl-C while the world is silent exits 130 before the world timeout",
          status == 130 and took < 8, f"exit {status} after {took:.1f} s")
    check("the silent world's trace ends with the mission event",
          bool(events) and events[-1].get("reason") == "interrupted", json.dumps(events[-1:]))
    check("no process of the silent world is left", not no_world_left(marker))

    # A second signal while the world ignores `halt`, its input's end and
    # SIGTERM: the graces are skipped, the trace still ends with the mission
    # event and the world is killed.
    proc, marker, trace = start("second", ["nohalt", "noterm"], ["--quiet"])
    wait_for(crawling(trace), 20)
    proc.send_signal(signal.SIGINT)
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    status = finish(proc, 20)
    stderr = stderr_of(proc)
    events = read_trace(trace)
    check("a second Ctrl-C ends the run with exit 130", status == 130, f"exit {status}")
    check("after a second Ctrl-C the trace still ends with the mission event",
          bool(events) and events[-1].get("event") == "mission", json.dumps(events[-1:]))
    check("a second Ctrl-C skips the graces (no SIGTERM warning)",
          "sending it SIGTERM" not in stderr, stderr)
    check("no process of the world is left after a second Ctrl-C", not no_world_left(marker))

    # A world that ignores `halt` (and SIGTERM) at the end of a mission that
    # succeeded: SIGTERM after the grace, then SIGKILL, each with a warning.
    proc, marker, trace = start("nohalt", ["finish", "nohalt", "noterm"], ["--quiet"])
    status = finish(proc, 30)
    stderr = stderr_of(proc)
    check("a world that ignores halt does not change the run's status", status == 0,
          f"exit {status}, stderr {stderr!r}")
    check("a world that ignores halt is warned about, then sent SIGTERM and SIGKILL",
          "did not exit within 2 s of `halt`; sending it SIGTERM" in stderr
          and "did not exit within 1 s of SIGTERM; killing it" in stderr, stderr)
    check("no process of the world that ignored halt is left", not no_world_left(marker))

    # `marie run ... | head -1`: the live view's reader goes away; the run
    # ends quietly with the world stopped and the trace complete.
    proc, marker, trace = start("pipe", ["toggle", "noeof"], stdout=subprocess.PIPE)
    head = subprocess.Popen(["head", "-1"], stdin=proc.stdout, stdout=subprocess.DEVNULL)
    proc.stdout.close()
    status = finish(proc, 20)
    head.wait()
    stderr = stderr_of(proc)
    events = read_trace(trace)
    # The world ignores the end of its input: the warnings about it are all.
    complaints = [line for line in stderr.splitlines()
                  if not line.startswith("marie: warning: world process")]
    check("marie run | head -1 exits 141 (SIGPIPE) quietly", status == 141 and not complaints,
          f"exit {status}, stderr {stderr!r}")
    check("marie run | head -1 leaves a complete trace",
          bool(events) and events[-1].get("event") == "mission"
          and events[-1].get("reason") == "broken_pipe", json.dumps(events[-1:]))
    check("marie run | head -1 leaves no process of the world", not no_world_left(marker))

    # `marie experiment` stops at SIGTERM too, after the trials under way.
    proc, marker, _ = start("experiment", ["silent", "noeof"], ["--trials", "20", "-j", "1"],
                            command="experiment")
    wait_for(lambda: bool(marked_processes(marker)), 20)
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    status = finish(proc, 20)
    stderr = stderr_of(proc)
    check("SIGTERM ends marie experiment with exit 143", status == 143,
          f"exit {status}, stderr {stderr!r}")
    check("marie experiment says which signal stopped it", "stopped by SIGTERM after" in stderr,
          stderr)
    check("no process of the experiment's world is left", not no_world_left(marker))

    # Worlds that go wrong, each reported in the project's words.
    def run_to_end(name, options, extra=(), seconds=20):
        proc, marker, _ = start(name, options, ["--quiet"] + list(extra))
        status = finish(proc, seconds)
        stderr = stderr_of(proc)
        return status, stderr, marker

    status, stderr, marker = run_to_end("flood", ["flood"])
    check("a world that floods events without done is a world error naming the limit",
          status == 3 and "more than 10000 events in its answer to `tick`" in stderr,
          f"exit {status}, stderr {stderr[:300]!r}")
    check("no process of the flooding world is left", not no_world_left(marker))

    status, stderr, marker = run_to_end("segv", ["segv"])
    check("a world killed by SIGSEGV is reported by the signal's name",
          status == 3 and "was killed by SIGSEGV" in stderr, f"exit {status}, stderr {stderr!r}")
    no_world_left(marker)

    status, stderr, marker = run_to_end("stderr", ["stderr", "finish"])
    check("a world's stderr is passed through with its control characters escaped",
          status == 0 and "world says \\x1b[31mred\\x1b[0m\\x0dback\\x07\n" in stderr
          and "\x1b" not in stderr and "\r" not in stderr, f"exit {status}, stderr {stderr!r}")
    no_world_left(marker)

    started = time.time()
    status, stderr, marker = run_to_end("slowhello", ["slowhello"], ["--world-timeout", "1"], 25)
    check("the wait for hello honours --world-timeout",
          status == 3 and "did not answer `hello` within 1 s" in stderr
          and time.time() - started < 20, f"exit {status}, stderr {stderr!r}")
    check("no process of the slow world is left", not no_world_left(marker))

    for value in ["nan", "inf", "1e300", "-1", "0"]:
        status, stderr, marker = run_to_end("timeout-" + value, ["finish"],
                                            ["--world-timeout", value])
        check(f"--world-timeout {value} is a usage error", status == 2,
              f"exit {status}, stderr {stderr!r}")

sys.exit(0 if all(results) else 1)
