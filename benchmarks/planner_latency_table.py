#!/usr/bin/env python3
"""The table of docs/experiment.md, "Measured: a planner that takes time":
hallway trials at planner latencies 0, 0.5 s and 2 s for marie2001,
marie2001+predict unranked and marie2001+predict with a failure model learned
on other seeds, then --predict-budget 1 unranked against learned at 2 s.
Prints the commands it runs, the table, and checks the targets of the issue:
at 2 s, +predict waits at least 70 % less than marie2001 with a success rate
within 2 points; at budget 1 the learned model uses more preparations.

usage: benchmarks/planner_latency_table.py build/release/marie
           [--trials 1000] [--seed 0] [--learn-seed 7] [--jobs 2] [--model FILE]
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

PLAN = "examples/hallway/hallway.plan"
LATENCIES = ("0", "0.5s", "2s")


def experiment(marie, args, jobs):
    command = [marie, "experiment", PLAN, "--world", "hallway", "--jobs", str(jobs), *args]
    print("$ nice " + " ".join(command[0:1] + command[1:]), file=sys.stderr, flush=True)
    result = subprocess.run(["nice", "-n", "10", *command], capture_output=True, text=True)
    if result.returncode != 0:
        sys.exit(f"exit {result.returncode}: {result.stderr}")
    return result.stdout


def row(label, s):
    low, high = s["success_ci95"]
    median = s["median_mission_time_s"]
    p = s["prediction"]
    return (f"| {label} | {100 * s['success_rate']:.1f} % [{100 * low:.1f}, {100 * high:.1f}] | "
            f"{median:.1f} s | {s['planner_wait_s']:.2f} s | "
            f"{100 * p['hit_rate']:.1f} % ({p['used']:,} of {s['picks']:,} picks; "
            f"{p['made']:,} made) |")


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("marie")
    parser.add_argument("--trials", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--learn-seed", type=int, default=7)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--model", help="where to keep the learned model (default: a temporary file)")
    o = parser.parse_args()
    trials = ["--trials", str(o.trials)]
    with tempfile.TemporaryDirectory() as tmp:
        model = o.model or os.path.join(tmp, "hallway-model.json")
        experiment(o.marie, [*trials, "--planner", "marie2001", "--seed", str(o.learn_seed),
                             "--learn", model, "--format", "json"], o.jobs)
        measured = {}
        for latency in LATENCIES:
            common = [*trials, "--seed", str(o.seed), "--planner-latency", latency, "--format", "json"]
            both = json.loads(experiment(o.marie, [*common, "--planner", "marie2001,marie2001+predict"],
                                         o.jobs))["strategies"]
            learned = json.loads(experiment(o.marie, [*common, "--planner", "marie2001+predict",
                                                      "--predict-model", model], o.jobs))["strategies"]
            measured[latency] = (both["marie2001"], both["marie2001+predict"],
                                 learned["marie2001+predict"])
        common = [*trials, "--seed", str(o.seed), "--planner-latency", "2s", "--predict-budget", "1",
                  "--planner", "marie2001+predict", "--format", "json"]
        budget_plain = json.loads(experiment(o.marie, common, o.jobs))["strategies"]["marie2001+predict"]
        budget_learned = json.loads(experiment(o.marie, [*common, "--predict-model", model],
                                               o.jobs))["strategies"]["marie2001+predict"]

    print("| latency | strategy | success [95 % CI] | median time (successes) | planner wait per trial | "
          "hit rate (prepared choices used) |")
    print("|---|---|---|---|---|---|")
    for latency, (plain, ahead, learned) in measured.items():
        for label, s in (("`marie2001`", plain), ("`marie2001+predict`", ahead),
                         ("`marie2001+predict`, learned model", learned)):
            print(f"| {latency} " + row(label, s))
    print()
    print("--predict-budget 1 at 2 s:")
    print("| model | success [95 % CI] | median time (successes) | planner wait per trial | hit rate |")
    print("|---|---|---|---|---|")
    print(row("unranked", budget_plain))
    print(row("learned", budget_learned))

    plain, ahead, learned = measured["2s"]
    failures = []
    cut = 1 - ahead["planner_wait_s"] / plain["planner_wait_s"]
    print(f"\nat 2 s +predict waits {100 * cut:.1f} % less than marie2001 (target: at least 70 %)")
    if cut < 0.70:
        failures.append("+predict does not wait 70 % less")
    points = 100 * abs(ahead["success_rate"] - plain["success_rate"])
    print(f"success rates differ by {points:.1f} points (target: at most 2)")
    if points > 2:
        failures.append("success rates differ by more than 2 points")
    used = (budget_plain["prediction"]["used"], budget_learned["prediction"]["used"])
    print(f"budget 1: unranked uses {used[0]}, learned {used[1]} (target: learned more)")
    if used[1] <= used[0]:
        failures.append("the learned model does not use more preparations at budget 1")
    for f in failures:
        print("MISSED: " + f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
