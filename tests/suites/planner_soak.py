#!/usr/bin/env python3
"""Soak run of the remote planner (docs/runtime.md, "The planner service"):
1,000 delivery missions with `--planner remote:127.0.0.1:PORT` against a
`marie planner serve` that is killed (SIGKILL) and restarted on the same port
at random moments. Every run must end with a `mission` event and a trace of
valid JSON lines, and succeed: whenever the server is gone or cut off
mid-answer, the run chooses locally.

Under the sanitizers (MARIE_SANITIZED set, or `asan` in the binary's path) it
makes 200 runs. Prints the runs, the kills and the clean endings."""
import json
import os
import random
import re
import select
import signal
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor

marie = os.path.abspath(sys.argv[1])
root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
plan = os.path.join(root, "examples", "quickstart", "delivery.plan")
world = os.path.join(root, "examples", "quickstart", "delivery.world")
sanitized = bool(os.environ.get("MARIE_SANITIZED")) or "asan" in marie
RUNS = 200 if sanitized else 1000
PARALLEL = 4
DEADLINE_S = 600 if sanitized else 300  # for the whole soak: "does it end at all"


def start_server(port):
    proc = subprocess.Popen([marie, "planner", "serve", plan, "--port", str(port)],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    ready, _, _ = select.select([proc.stdout], [], [], 30)
    banner = proc.stdout.readline() if ready else ""
    found = re.search(r"127\.0\.0\.1:(\d+)", banner)
    return proc, int(found.group(1)) if found else None


class Chaos:
    """Kills the server at random moments and starts it again on the same port."""

    def __init__(self):
        self.rng = random.Random(2001)
        self.proc, self.port = start_server(0)
        self.kills = 0
        self.restart_failures = 0
        self.done = threading.Event()
        self.thread = threading.Thread(target=self.run, daemon=True)

    def run(self):
        while not self.done.wait(self.rng.uniform(0.02, 0.4)):
            self.proc.kill()
            self.proc.wait()
            self.kills += 1
            if self.done.wait(self.rng.uniform(0, 0.2)):
                return
            for _ in range(20):  # the port may still be held for a moment
                self.proc, port = start_server(self.port)
                if port == self.port:
                    break
                self.proc.wait()
                time.sleep(0.05)
            else:
                self.restart_failures += 1

    def stop(self):
        self.done.set()
        self.thread.join()
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


def one_run(index, tmp, port):
    trace = os.path.join(tmp, f"run{index}.jsonl")
    proc = subprocess.run([marie, "run", plan, "--world", world, "--seed", str(index),
                           "--planner", f"remote:127.0.0.1:{port}", "--quiet", "--trace", trace],
                          capture_output=True, timeout=60)
    try:
        with open(trace, encoding="utf-8") as f:
            events = [json.loads(line) for line in f]
    except (OSError, UnicodeDecodeError, ValueError) as error:
        return False, False, 0, 0, f"run {index}: trace unreadable: {error}"
    os.remove(trace)
    replans = [e for e in events if e["event"] == "replan"]
    remote = sum(1 for e in replans if e["step"] == "remote")
    ended = events != [] and events[-1]["event"] == "mission"
    succeeded = ended and events[-1]["outcome"] == "success" and proc.returncode == 0
    detail = "" if succeeded else f"run {index}: exit {proc.returncode}, last {events[-1:]}"
    return ended, succeeded, remote, len(replans) - remote, detail


with tempfile.TemporaryDirectory() as tmp:
    chaos = Chaos()
    if chaos.port is None:
        print("FAIL the planner service did not start")
        sys.exit(1)
    chaos.thread.start()
    started = time.monotonic()
    outcomes = []
    try:
        with ThreadPoolExecutor(PARALLEL) as pool:
            futures = [pool.submit(one_run, i, tmp, chaos.port) for i in range(RUNS)]
            for future in futures:
                left = DEADLINE_S - (time.monotonic() - started)
                outcomes.append(future.result(timeout=max(1, left)))
    finally:
        chaos.stop()
    took = time.monotonic() - started

ended = sum(o[0] for o in outcomes)
succeeded = sum(o[1] for o in outcomes)
remote = sum(o[2] for o in outcomes)
local = sum(o[3] for o in outcomes)
failures = [o[4] for o in outcomes if o[4]]
print(f"{RUNS} runs in {took:.1f} s, {chaos.kills} kills of the server: {ended} ended with a "
      f"mission event and a valid trace, {succeeded} succeeded; replans answered by the server "
      f"{remote}, chosen locally {local}")
for detail in failures[:10]:
    print("     " + detail)
ok = (ended == RUNS and succeeded == RUNS and chaos.kills > 0 and remote > 0 and local > 0
      and chaos.restart_failures == 0)
print(("ok   " if ok else "FAIL ") + "every run against a server killed at random moments ends "
      "cleanly and succeeds" + ("" if chaos.restart_failures == 0
                                else f" ({chaos.restart_failures} restarts failed)"))
sys.exit(0 if ok else 1)
