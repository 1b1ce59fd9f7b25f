#!/usr/bin/env python3
"""The monitor's pause reaching an `exec:` world (docs/monitor.md, docs/world-protocol.md).

usage: world_pause.py MARIE_BINARY

Runs `marie run --realtime --monitor 0 --monitor-control --monitor-paused`
against tests/worlds/protocol_world.py and drives the pause with the page's
control endpoint (plain HTTP POSTs, no browser). A world that announced
`pause` in its hello is sent `pause` when the hold begins and `resume` when
the run goes on (a step: resume, one tick, pause again), with no `tick` in
between; a world that did not announce it, or a run without --realtime, is
sent neither. Every process it starts is killed whatever happens.
"""
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.request

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
WORLD = os.path.join(REPO, "tests", "worlds", "protocol_world.py")
DEADLINE = 30.0  # seconds for anything the run should do: generous
FAILURES = []
PROCESSES = []

# `drive` takes 1 s in the protocol world; its `obstacle` sensor changes at 0.5 s.
PLAN = """
flags { at_goal }
sensors { obstacle }
operation drive(speed: speed = 0.4 m/s);

mission m {
  final: at_goal;
  simple drive() { turn_on: at_goal; }
}
"""


def check(condition, message):
    if not condition:
        FAILURES.append(message)
        print("FAIL:", message)
    return condition


class Run:
    """One `marie run` with its monitor, and the lines its world received."""

    def __init__(self, marie, folder, name, mode, realtime):
        self.log = os.path.join(folder, name + ".log")
        self.trace = os.path.join(folder, name + ".jsonl")
        plan = os.path.join(folder, "drive.plan")
        with open(plan, "w") as f:
            f.write(PLAN)
        world = f"exec:python3 {WORLD} {mode} {os.path.join(folder, name + '.pid')} {self.log}"
        args = [marie, "run", plan, "--world", world, "--quiet", "--trace", self.trace,
                "--monitor", "0", "--monitor-control", "--monitor-paused"]
        if realtime:
            args.append("--realtime")
        self.process = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                        text=True, start_new_session=True)
        PROCESSES.append(self.process)
        self.lines = []
        self.url = None
        found = threading.Event()

        def read():
            for line in self.process.stderr:
                self.lines.append(line)
                m = re.search(r"monitor at (http://\S+/)", line)
                if m and not found.is_set():
                    self.url = m.group(1)
                    found.set()
            found.set()

        threading.Thread(target=read, daemon=True).start()
        if not found.wait(DEADLINE) or self.url is None:
            raise RuntimeError("marie named no address: " + "".join(self.lines))

    def post(self, action):
        request = urllib.request.Request(self.url + "api/control?do=" + action, data=b"",
                                         method="POST")
        try:
            return urllib.request.urlopen(request, timeout=DEADLINE).status
        except urllib.error.HTTPError as e:
            return e.code

    def received(self):
        """The world's requests so far, as JSON objects."""
        try:
            with open(self.log) as f:
                return [json.loads(line) for line in f if line.endswith("\n")]
        except FileNotFoundError:
            return []

    def wait_for(self, predicate, what):
        until = time.time() + DEADLINE
        while time.time() < until:
            if predicate(self.received()):
                return True
            time.sleep(0.02)
        return check(False, f"the world never received {what}: {self.received()}")

    def wait(self):
        try:
            return self.process.wait(timeout=DEADLINE)
        except subprocess.TimeoutExpired:
            check(False, f"marie did not end within {DEADLINE} s")
            return None


def count(kind):
    return lambda requests: sum(1 for r in requests if r["type"] == kind)


def ticks_after_start(requests):
    """The ticks after the one at 0 s, which starts the root before the first hold."""
    return [r["ms"] for r in requests if r["type"] == "tick" and r["ms"] > 0]


def pauses_and_resumes(requests):
    return [(r["type"], r["ms"]) for r in requests if r["type"] in ("pause", "resume")]


def trace_ends_well(path):
    with open(path) as f:
        events = [json.loads(line) for line in f if line.strip()]
    return bool(events) and events[-1]["event"] == "mission" and events[-1]["outcome"] == "success"


def announced(marie, folder):
    """A world that announced `pause`: told when each hold begins and ends."""
    run = Run(marie, folder, "announced", "pausable", realtime=True)
    if not run.wait_for(lambda r: count("pause")(r) == 1, "the `pause` of the first hold"):
        return
    check(run.post("step") == 200, "the step is accepted")
    if not run.wait_for(lambda r: count("pause")(r) == 2, "the `pause` after the step's tick"):
        return
    check(run.post("resume") == 200, "the resume is accepted")
    check(run.wait() == 0, "the resumed run succeeds: " + "".join(run.lines))
    requests = run.received()
    check(pauses_and_resumes(requests) ==
          [("pause", 0), ("resume", 0), ("pause", 100), ("resume", 100)],
          f"pause and resume at each hold's start and end: {pauses_and_resumes(requests)}")
    held = False
    ticks_held = []
    for r in requests:
        if r["type"] in ("pause", "resume"):
            held = r["type"] == "pause"
        elif r["type"] == "tick" and held:
            ticks_held.append(r["ms"])
    check(not ticks_held, f"no tick between a `pause` and its `resume`: {ticks_held}")
    steps = ticks_after_start(requests)[:2]
    check(steps == [100, 200] and requests[-1]["type"] == "halt",
          f"the step's tick, then the run to its `halt`: {[r['type'] for r in requests]}")
    check(trace_ends_well(run.trace), "the trace ends with the mission's success")


def not_told(marie, folder, name, mode, realtime, why):
    """A world that is sent neither request: the same holds, a step between them."""
    run = Run(marie, folder, name, mode, realtime)
    run.wait_for(lambda r: count("hello")(r) == 1, "its `hello`")
    time.sleep(0.5)  # held: time enough for a request that should not come
    check(not ticks_after_start(run.received()), f"{why}: no tick while held")
    check(run.post("step") == 200, "the step is accepted")
    run.wait_for(lambda r: ticks_after_start(r) == [100], "the step's tick")
    time.sleep(0.5)
    check(ticks_after_start(run.received()) == [100], f"{why}: held again after the step")
    check(run.post("resume") == 200, "the resume is accepted")
    check(run.wait() == 0, "the resumed run succeeds: " + "".join(run.lines))
    check(pauses_and_resumes(run.received()) == [],
          f"{why}: no `pause` or `resume` is sent: {pauses_and_resumes(run.received())}")
    check(trace_ends_well(run.trace), f"{why}: the trace ends with the mission's success")


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    marie = os.path.abspath(sys.argv[1])

    def stopped(number, frame):  # SIGTERM (a timeout) cleans up as Ctrl-C does
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, stopped)
    cases = [
        ("announced", lambda folder: announced(marie, folder)),
        ("not_announced", lambda folder: not_told(marie, folder, "silent", "normal", True,
                                                  "a world that did not announce `pause`")),
        ("not_realtime", lambda folder: not_told(marie, folder, "simulated", "pausable", False,
                                                 "a run without --realtime")),
    ]
    passed = failed = 0
    with tempfile.TemporaryDirectory() as folder:
        try:
            for name, case in cases:
                before = len(FAILURES)
                began = time.time()
                try:
                    case(folder)
                except Exception as e:
                    check(False, f"{name}: {type(e).__name__}: {e}")
                ok = len(FAILURES) == before
                passed += ok
                failed += not ok
                print(f"{'ok' if ok else 'FAILED'}: {name} ({time.time() - began:.1f} s)")
        finally:
            for p in PROCESSES:
                if p.poll() is None:
                    os.killpg(p.pid, signal.SIGKILL)
                    p.wait()
    print(f"{passed} passed, {failed} failed")
    return 1 if FAILURES else 0


if __name__ == "__main__":
    sys.exit(main())
