#!/usr/bin/env python3
"""Planner latency and working ahead end to end (docs/runtime.md, "Planner
latency" and "Working ahead"; docs/experiment.md, "Learning where a plan
fails"): the experiment summary's `planner_wait_s` and `prediction`, the text
rows, `--learn` written and read back by `--predict-model`, zero latency
changing nothing, and the usage errors.

Usage: python3 tests/suites/planner_latency.py PATH/TO/marie   (from the repo root)
"""
import json
import os
import re
import select
import signal
import subprocess
import sys
import tempfile

CASES = "tests/cases"
USED = f"{CASES}/38_prepared_choice_used"
WAIT = f"{CASES}/37_latency_during_breaks_while_waiting"
TIMING_KEYS = ("planner_time_s", "wall_time_s")


def run(marie, *args, timeout=120):
    return subprocess.run([marie, *args], capture_output=True, text=True, timeout=timeout)


def check(condition, message):
    if not condition:
        raise AssertionError(message)


def experiment(marie, case, *args):
    result = run(marie, "experiment", f"{case}/case.plan", "--world", f"{case}/case.world",
                 "--jobs", "2", *args)
    check(result.returncode == 0, f"exit {result.returncode}: {result.stderr.strip()}")
    return result.stdout


def summary(marie, case, *args):
    return json.loads(experiment(marie, case, "--format", "json", *args))["strategies"]


def case_summary_keys(marie):
    s = summary(marie, USED, "--trials", "6", "--planner", "first,first+predict",
                "--planner-latency", "2s")
    check(list(s) == ["first", "first+predict"], f"strategies {list(s)}")
    first, ahead = s["first"], s["first+predict"]
    # Each trial's drive fails at 3 s; on demand the answer takes 2 s, prepared it is there.
    check(first["planner_wait_s"] == 2.0, f"first waits {first['planner_wait_s']}")
    check(first["prediction"] == {"made": 0, "used": 0, "discarded": 0, "hit_rate": 0.0},
          f"first prediction {first['prediction']}")
    check(ahead["planner_wait_s"] == 0.0, f"+predict waits {ahead['planner_wait_s']}")
    p = ahead["prediction"]
    check(p["used"] == 6 and p["hit_rate"] == 1.0, f"+predict prediction {p}")
    check(p["made"] == p["used"] + p["discarded"], f"made is not used + discarded: {p}")
    check(ahead["median_mission_time_s"] == 3.0 and first["median_mission_time_s"] == 5.0,
          f"median times {first['median_mission_time_s']} {ahead['median_mission_time_s']}")
    text = experiment(marie, USED, "--trials", "2", "--planner", "first,first+predict",
                      "--planner-latency", "2s")
    check("planner wait" in text and "2.00 s per trial" in text, f"no planner wait row:\n{text}")
    check("prepared: used, discarded" in text, f"no prepared row:\n{text}")
    plain = experiment(marie, USED, "--trials", "2", "--planner", "first")
    check("planner wait" not in plain, f"a planner wait row without latency:\n{plain}")


def case_shards_keep_the_wait(marie):
    args = ("--trials", "4", "--planner", "first,first+predict", "--planner-latency", "2s")
    single = summary(marie, USED, *args)
    with tempfile.TemporaryDirectory() as tmp:
        files = []
        for k in (1, 2):
            files.append(os.path.join(tmp, f"shard{k}.json"))
            experiment(marie, USED, *args, "--shard", f"{k}/2", "--output", files[-1])
        result = run(marie, "experiment", "merge", *files, "--format", "json")
        check(result.returncode == 0, f"merge: {result.stderr}")
        merged = json.loads(result.stdout)["strategies"]
    for name in single:
        for key in ("planner_wait_s", "prediction"):
            check(merged[name][key] == single[name][key],
                  f"{name} {key}: merged {merged[name][key]}, single {single[name][key]}")


def case_zero_latency_changes_nothing(marie):
    args = ("--trials", "4", "--planner", "marie2001,first", "--seed", "3")
    before = summary(marie, WAIT, *args)
    after = summary(marie, WAIT, *args, "--planner-latency", "0")
    strip = lambda s: {n: {k: v for k, v in x.items() if k not in TIMING_KEYS} for n, x in s.items()}
    check(strip(before) == strip(after), "--planner-latency 0 changed the summary")
    for name, s in after.items():
        check(s["planner_wait_s"] == 0 and s["prediction"]["made"] == 0, f"{name}: {s}")


def case_learn_round_trip(marie):
    with tempfile.TemporaryDirectory() as tmp:
        model = os.path.join(tmp, "model.json")
        experiment(marie, WAIT, "--trials", "5", "--planner", "first", "--planner-latency", "2s",
                   "--learn", model)
        with open(model, encoding="utf-8") as f:
            learned = json.load(f)
        check(learned["marie_failure_model"] == 1 and learned["trials"] == 5, f"header {learned}")
        drive = learned["nodes"].get("m/go/drive")
        check(drive == {"failed": 5, "reasons": {"operation": 5}, "flags": {}},
              f"m/go/drive learned as {drive}")
        go = learned["nodes"].get("m/go")
        check(go == {"failed": 5, "reasons": {"during": 5}, "flags": {"alarm": 5}},
              f"m/go learned as {go}")
        check("m" not in learned["nodes"], "the successful mission was learned as a failure")
        s = summary(marie, WAIT, "--trials", "3", "--planner", "first+predict",
                    "--planner-latency", "2s", "--predict-model", model, "--predict-budget", "1")
        check(s["first+predict"]["successes"] == 3, f"with the model: {s}")

        broken = os.path.join(tmp, "broken.json")
        with open(broken, "w", encoding="utf-8") as f:
            f.write('{"marie_failure_model": 1, "trials": 2, "nodes": {"m/go": {"failed": "x"}}}')
        result = run(marie, "experiment", f"{WAIT}/case.plan", "--world", f"{WAIT}/case.world",
                     "--planner", "first+predict", "--predict-model", broken)
        check(result.returncode == 2, f"a malformed model: exit {result.returncode}")
        check("is not a failure model of `marie experiment --learn`: nodes.`m/go`.failed must be "
              "a whole number" in result.stderr, f"a malformed model: {result.stderr}")
        result = run(marie, "run", f"{WAIT}/case.plan", "--quiet", "--planner", "first+predict",
                     "--predict-model", os.path.join(tmp, "missing.json"))
        check(result.returncode == 2 and "cannot read the --predict-model" in result.stderr,
              f"a missing model: {result.returncode} {result.stderr}")


def case_remote_strategy_works_ahead(marie):
    # A `marie planner serve` on a free loopback port answers the preparations
    # of `remote:...+predict` on their own connection; the prepared answer is used.
    server = subprocess.Popen([marie, "planner", "serve", f"{USED}/case.plan", "--port", "0",
                               "--planner", "first"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        ready, _, _ = select.select([server.stdout], [], [], 30)
        found = re.search(r"127\.0\.0\.1:(\d+)", server.stdout.readline() if ready else "")
        check(found is not None, "planner serve did not start")
        with tempfile.TemporaryDirectory() as tmp:
            trace = os.path.join(tmp, "trace.jsonl")
            result = run(marie, "run", f"{USED}/case.plan", "--world", f"{USED}/case.world",
                         "--quiet", "--trace", trace, "--planner-latency", "2s", "--planner",
                         f"remote:127.0.0.1:{found.group(1)}+predict")
            check(result.returncode == 0, f"exit {result.returncode}: {result.stderr}")
            with open(trace, encoding="utf-8") as f:
                replans = [json.loads(l) for l in f if '"replan"' in l]
        check(len(replans) == 1 and replans[0].get("prepared") is True
              and replans[0]["step"] == "remote" and replans[0]["t"] == 3.0,
              f"replans {replans}")
    finally:
        if server.poll() is None:
            server.send_signal(signal.SIGTERM)
            try:
                server.wait(timeout=10)
            except subprocess.TimeoutExpired:
                server.kill()
                server.wait()


def case_usage_errors(marie):
    plan = f"{WAIT}/case.plan"
    for args, words in (
            (["--planner-latency", "-1s"], "--planner-latency expects a duration of 0 or more"),
            (["--planner-latency", "soon"], "--planner-latency expects a duration of 0 or more"),
            (["--planner", "first+predict", "--predict-budget", "0"], "from 1 to 1000"),
            (["--planner", "first+predict+predict"], "`+predict` may be given once"),
            (["--predict-budget", "2"], "need a strategy that works ahead"),
    ):
        result = run(marie, "run", plan, "--quiet", *args)
        check(result.returncode == 2, f"run {args}: exit {result.returncode}")
        check(words in result.stderr, f"run {args}: {result.stderr.strip()}")
    result = run(marie, "experiment", plan, "--planner-latency", "-2", "--trials", "1")
    check(result.returncode == 2 and "--planner-latency expects" in result.stderr,
          f"experiment -2: {result.returncode} {result.stderr.strip()}")
    result = run(marie, "experiment", plan, "--predict-budget", "0", "--trials", "1")
    check(result.returncode == 2 and "--predict-budget" in result.stderr,
          f"experiment budget 0: {result.returncode} {result.stderr.strip()}")


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    marie = os.path.abspath(sys.argv[1])
    failed = 0
    for name, case in sorted(globals().items()):
        if not name.startswith("case_"):
            continue
        try:
            case(marie)
            print(f"ok   {name[5:]}")
        except (AssertionError, subprocess.TimeoutExpired, ValueError, KeyError) as error:
            failed += 1
            print(f"FAIL {name[5:]}: {error}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
