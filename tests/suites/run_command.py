#!/usr/bin/env python3
"""End-to-end checks of `marie run`: Ctrl-C leaves a complete trace and exits
130; the same inputs give the same trace byte for byte; exit statuses; the
live view's reasons with --explain; the `remote:HOST:PORT` strategy against a `marie planner serve` on loopback."""
import json
import os
import re
import select
import signal
import subprocess
import sys
import tempfile
import time

marie = os.path.abspath(sys.argv[1])
root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
runs = os.path.join(root, "tests", "runs")
results = []


def check(name, ok, detail=""):
    results.append(ok)
    print(("ok   " if ok else "FAIL ") + name + ("" if ok else f": {detail}"))


def read_trace(path):
    with open(path, encoding="utf-8") as f:
        return [json.loads(line) for line in f]


with tempfile.TemporaryDirectory() as tmp:
    # Interrupt: a real SIGINT while the mission runs in real time.
    trace = os.path.join(tmp, "interrupted.jsonl")
    proc = subprocess.Popen([marie, "run", os.path.join(runs, "slow.plan"), "--world",
                             os.path.join(runs, "slow.world"), "--realtime", "--quiet",
                             "--trace", trace], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.time() + 20
    while time.time() < deadline:
        if os.path.exists(trace) and any('"replan"' in l for l in open(trace, encoding="utf-8")):
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
    check("Ctrl-C exits 130", proc.returncode == 130, f"exit {proc.returncode}")
    try:
        events = read_trace(trace)
        last = events[-1]
        check("Ctrl-C leaves a complete trace ending in the mission event",
              last["event"] == "mission" and last["outcome"] == "failure"
              and last.get("reason") == "interrupted", json.dumps(last))
        check("the interrupted trace halts the running nodes first",
              any(e["event"] == "failure" and e["reason"] == "aborted" for e in events), "")
    except (ValueError, IndexError, OSError) as error:
        check("Ctrl-C leaves a complete trace", False, str(error))

    # Determinism: twice the same command, byte for byte.
    plan = os.path.join(root, "examples", "quickstart", "delivery.plan")
    world = os.path.join(root, "examples", "quickstart", "delivery.world")
    traces = []
    for i in range(2):
        path = os.path.join(tmp, f"same{i}.jsonl")
        subprocess.run([marie, "run", plan, "--world", world, "--seed", "7", "--quiet", "--trace", path],
                       capture_output=True, timeout=60)
        traces.append(open(path, "rb").read())
    check("the same inputs give the same trace byte for byte", traces[0] == traces[1] and traces[0] != b"")

    # Exit statuses.
    bad = os.path.join(tmp, "bad.plan")
    with open(bad, "w") as f:
        f.write("flags { a }\nmission m { final: b; }\n")
    proc = subprocess.run([marie, "run", bad, "--trace", os.path.join(tmp, "none.jsonl")],
                          capture_output=True, text=True, timeout=60)
    check("a plan that does not compile exits 2 and writes no trace",
          proc.returncode == 2 and not os.path.exists(os.path.join(tmp, "none.jsonl")),
          f"exit {proc.returncode}")
    proc = subprocess.run([marie, "run", plan, "--world", os.path.join(tmp, "missing.world")],
                          capture_output=True, text=True, timeout=60)
    check("a missing world file exits 3 with a message", proc.returncode == 3 and "missing.world" in proc.stderr,
          f"exit {proc.returncode}: {proc.stderr[-200:]}")
    proc = subprocess.run([marie, "run", plan, "--planner", "best"], capture_output=True, text=True, timeout=60)
    check("an unknown planner is a usage error naming the valid ones",
          proc.returncode == 2 and "marie2001" in proc.stderr, f"exit {proc.returncode}: {proc.stderr[-200:]}")
    proc = subprocess.run([marie, "run", plan, "--tick", "fast"], capture_output=True, text=True, timeout=60)
    check("a malformed --tick is a usage error", proc.returncode == 2 and "--tick" in proc.stderr,
          f"exit {proc.returncode}")
    proc = subprocess.run([marie, "run", plan, "--world", world], capture_output=True, text=True, timeout=60)
    check("the live view shows the planner stepping in",
          proc.returncode == 0 and "planner inserts" in proc.stdout and "\x1b[" not in proc.stdout,
          proc.stdout[-300:])

    # --explain: under each planner line, the reason the trace's explanation gives.
    path = os.path.join(tmp, "explained.jsonl")
    proc = subprocess.run([marie, "run", plan, "--world", world, "--explain", "--trace", path],
                          capture_output=True, text=True, timeout=60)
    lines = proc.stdout.splitlines()
    reasons = [lines[i + 1].strip() for i, line in enumerate(lines[:-1]) if "planner inserts" in line]
    replans = [e for e in read_trace(path) if e["event"] == "replan"] if os.path.exists(path) else []
    check("--explain puts one reason under each planner line, as the trace explains it",
          proc.returncode == 0 and replans != [] and len(reasons) == len(replans)
          and all(r.startswith(f"why: {e['node']}: inserted {e['macro']} (") for r, e in zip(reasons, replans))
          and reasons[0] == "why: deliver: inserted replan_route (random: no usable macro achieves a "
                            "goal or an unmet precondition; the only usable macro)"
          and "why: deliver: inserted drive_rest (precondition at_room of hand_over_parcel; "
              "the only candidate)" in reasons,
          "\n".join(lines[-30:]))
    plain = subprocess.run([marie, "run", plan, "--world", world], capture_output=True, text=True,
                           timeout=60)
    check("without --explain the same live view has no reasons",
          "why:" not in plain.stdout and reasons != []
          and [l for l in lines if not l.lstrip().startswith("why: ")] == plain.stdout.splitlines(),
          plain.stdout[-300:])
    proc = subprocess.run([marie, "run", "--help"], capture_output=True, text=True, timeout=60)
    check("run --help documents --explain", "--explain" in proc.stdout, proc.stdout[-300:])

    # The remote planner: a server on a free loopback port answers every replan
    # of a run and of an experiment's trials (docs/runtime.md, "remote").
    server = subprocess.Popen([marie, "planner", "serve", plan, "--port", "0"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        ready, _, _ = select.select([server.stdout], [], [], 20)
        banner = server.stdout.readline() if ready else ""
        found = re.search(r" on 127\.0\.0\.1:(\d+) ", banner)
        check("planner serve --port 0 says the port it listens on", found is not None, repr(banner))
        if found:
            strategy = f"remote:127.0.0.1:{found.group(1)}"
            path = os.path.join(tmp, "remote.jsonl")
            proc = subprocess.run([marie, "run", plan, "--world", world, "--planner", strategy,
                                   "--quiet", "--trace", path], capture_output=True, text=True,
                                  timeout=60)
            replans = [e for e in read_trace(path) if e["event"] == "replan"] if proc.returncode == 0 else []
            check("run --planner remote:HOST:PORT succeeds with the server's choices",
                  proc.returncode == 0 and replans != []
                  and all(e["step"] == "remote" and e["strategy"] == strategy and "note" not in e
                          for e in replans),
                  f"exit {proc.returncode}: {proc.stderr[-300:]} {replans[:2]}")
            proc = subprocess.run([marie, "experiment", plan, "--world", world, "--trials", "2",
                                   "--planner", strategy, "--format", "json"],
                                  capture_output=True, text=True, timeout=120)
            trials = (json.loads(proc.stdout)["strategies"].get(strategy, {}).get("trials")
                      if proc.returncode == 0 else None)
            check("experiment --planner remote:HOST:PORT runs its trials", trials == 2,
                  f"exit {proc.returncode}: {proc.stderr[-300:]}")
    finally:
        server.send_signal(signal.SIGINT)
        try:
            server.wait(timeout=20)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait()
    check("planner serve stops on Ctrl-C with status 0", server.returncode == 0,
          f"exit {server.returncode}: {server.stderr.read()[-200:]}")
    proc = subprocess.run([marie, "planner", "serve", plan, "--planner", "best", "--port", "0"],
                          capture_output=True, text=True, timeout=60)
    check("planner serve with an unknown strategy is a usage error naming the valid ones",
          proc.returncode == 2 and "remote:HOST:PORT" in proc.stderr,
          f"exit {proc.returncode}: {proc.stderr[-200:]}")

passed = sum(results)
print(f"{passed} passed, {len(results) - passed} failed")
sys.exit(0 if passed == len(results) else 1)
