#!/usr/bin/env python3
"""`marie experiment` beyond the hallway's Figure 7: the quick start's plan over
an exec world with random faults (every figure of the summary filled),
exec worlds given the trial's seed, number and parameters (trials differ, a
seed repeats), the example world of docs/world-protocol.md, sweeps of
hallway parameters with `--set` (points, report plots, shards by point and
trial) and `--shard auto` from a scheduler's environment.

Usage: python3 tests/suites/experiment_studies.py PATH/TO/marie   (from the repo root)
"""
import json
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from experiment import (PLAN, QUICKSTART, QUICKSTART_WORLD, TIMING_KEYS, check,  # noqa: E402
                        experiment_json, run)


DELIVERY_WORLD = "exec:python3 examples/quickstart/delivery_world.py"


def delivery(marie, *args, trials="40"):
    result = run(marie, "experiment", QUICKSTART, "--world", DELIVERY_WORLD, "--trials", trials,
                 *args, timeout=240)
    check(result.returncode == 0, f"exit {result.returncode}: {result.stderr.strip()}")
    return result


def case_any_plan_and_world(marie):
    """The quick start's plan over an exec world with random faults: every figure filled."""
    with tempfile.TemporaryDirectory() as folder:
        records = os.path.join(folder, "records.json")
        report = os.path.join(folder, "report")
        summary = json.loads(delivery(marie, "--planner", "marie2001,regress", "--format", "json",
                                      "--jobs", "2", "--output", records, "--report", report,
                                      trials="30").stdout)
        for name, s in summary["strategies"].items():
            check(0 < s["successes"] < s["trials"], f"{name}: {s['successes']} of {s['trials']}")
            low, high = s["success_ci95"]
            check(low < s["success_rate"] < high, f"{name}: interval {low}..{high}")
            classes = s["success_classes"]
            check(all(classes[c] > 0 for c in ("retry", "step_by_step", "both", "none")),
                  f"{name}: a success class is empty: {classes}")
            check(sum(classes.values()) == s["successes"], f"{name}: classes {classes}")
            nodes = s["failures_by_node"]
            check(nodes and all(node.startswith("deliver") and reasons
                                for node, reasons in nodes.items()), f"{name}: nodes {nodes}")
            check(sum(sum(r.values()) for r in nodes.values()) == s["failures"],
                  f"{name}: failures by node {nodes}")
            macros = s["macros"]
            check({"replan_route", "let_pass", "drive_rest"} <= set(macros), f"{name}: {macros}")
            for macro, m in macros.items():
                check(set(m) == {"inserted", "useless", "in_successes"}, f"{name}: {macro} {m}")
                check(0 <= m["useless"] <= m["inserted"] and 0 < m["in_successes"] <= s["successes"],
                      f"{name}: {macro} {m}")
            check(s["picks"] > 0 and 0 < s["useless_picks"] < s["picks"], f"{name}: picks")
            check(s["median_mission_time_s"] > 0, f"{name}: no median time")
            # A world that does not show its runs has no collisions or regions to give.
            check("collisions" not in s and "failures_by_region" not in s,
                  f"{name}: hallway-only figures for an exec world")
        # The text summary of the same records (merge prints what the run would).
        text = run(marie, "experiment", "merge", records).stdout
        for needle in ("failures by node (and reason)", "macros", "in successes", "let_pass"):
            check(needle in text, f"no {needle!r} in the text summary")
        check("collisions" not in text and "region" not in text, "hallway figures in the text")
        html = open(os.path.join(report, "index.html"), encoding="utf-8").read()
        for needle in ("Macros of", "let_pass", "<th>reason</th>", "deliver/"):
            check(needle in html, f"no {needle!r} in the report")
    return (f"marie2001 {summary['strategies']['marie2001']['success_rate']:.0%}, classes "
            f"{summary['strategies']['marie2001']['success_classes']}")


def trial_records(path):
    with open(path, encoding="utf-8") as f:
        document = json.load(f)
    return [{k: v for k, v in r.items() if k not in ("planner_s", "wall_s")}
            for r in document["records"]]


def case_exec_world_seeds(marie):
    """hello carries the seed, trial and parameters: trials differ, a seed repeats exactly."""
    with tempfile.TemporaryDirectory() as folder:
        def records(name, *args):
            path = os.path.join(folder, name)
            delivery(marie, "--planner", "marie2001", "--output", path, *args, trials="4")
            return trial_records(path)
        first, again = records("a.json", "--seed", "5"), records("b.json", "--seed", "5")
        check(first == again, "the same seed gave different trials")
        keys = ("success", "mission_time_ms", "picks", "failure_node")
        check(len({tuple(r[k] for k in keys) for r in first}) > 1,
              f"the trials of an exec world are all the same: {[r['mission_time_ms'] for r in first]}")
        other = records("c.json", "--seed", "6")
        check(other != first, "another seed gave the same trials")
        # The parameters reach the world: without route failures no trial retries.
        easy = records("d.json", "--seed", "5", "--set", "route_failure=0")
        check(not any(r["retry"] for r in easy), "route_failure=0 did not reach the world")
        hello = run(marie, "run", QUICKSTART, "--world",
                    "exec:python3 -c \"import sys; print(sys.stdin.readline(), file=sys.stderr)\"",
                    "--seed", "42", "--set", "speed_factor=1.5", "-q")
        line = hello.stderr.strip().splitlines()[0]
        message = json.loads(line)
        check(message["version"] == 2 and message["seed"] == 42 and message["trial"] == 0 and
              message["parameters"] == {"speed_factor": 1.5}, f"hello: {line}")
    return "seed 5 twice: equal; 4 trials: different; hello of marie run: seed 42, trial 0"


def case_protocol_docs_world(marie):
    """The example world of docs/world-protocol.md reads the seed and its parameter."""
    text = open("docs/world-protocol.md", encoding="utf-8").read()
    start = text.index("```python\n", text.index("## Writing a world")) + len("```python\n")
    with tempfile.TemporaryDirectory() as folder:
        world = os.path.join(folder, "world.py")
        with open(world, "w", encoding="utf-8") as f:
            f.write(text[start:text.index("```", start)])
        def records(name, *args):
            path = os.path.join(folder, name)
            result = run(marie, "experiment", QUICKSTART, "--world", f"exec:python3 {world}",
                         "--trials", "6", "--planner", "marie2001", "--output", path, *args)
            check(result.returncode == 0, f"exit {result.returncode}: {result.stderr.strip()}")
            return trial_records(path)
        faulty = records("a.json", "--set", "fault_rate=0.4")
        check(faulty == records("b.json", "--set", "fault_rate=0.4"), "a seed did not repeat")
        check(len({(r["success"], r["picks"]) for r in faulty}) > 1, "every trial the same")
        check(all(r["success"] and r["picks"] == 0 for r in records("c.json")),
              "without fault_rate an operation failed")
    return "seeded faults repeat, differ per trial, and follow --set fault_rate"


def case_sweep(marie):
    """--set over two hallway parameters: one summary per point, plots in the report."""
    with tempfile.TemporaryDirectory() as folder:
        args = ("--trials", "3", "--planner", "marie2001", "--seed", "2",
                "--set", "look_ahead=0.6,0.9", "--set", "obstacle_growth=0.3,0.4,0.5")
        summary = experiment_json(marie, *args, "--report", folder)
        points = summary["points"]
        check(len(points) == 6, f"{len(points)} points")
        check(points[0]["parameters"] == {"look_ahead": "0.6", "obstacle_growth": "0.3"} and
              points[5]["parameters"] == {"look_ahead": "0.9", "obstacle_growth": "0.5"},
              f"points {[p['parameters'] for p in points]}")
        for point in points:
            check(point["strategies"]["marie2001"]["trials"] == 3, f"point {point}")
        # The parameters change the runs: the same seeds give other trials elsewhere.
        times = {json.dumps(p["strategies"]["marie2001"]["mission_time_s"]) for p in points}
        check(len(times) > 1, "every point ran the same trials")
        html = open(os.path.join(folder, "index.html"), encoding="utf-8").read()
        for needle in ("The sweep", "Against <code>look_ahead</code>",
                       "Against <code>obstacle_growth</code>", "median mission time"):
            check(needle in html, f"no {needle!r} in the report")
        check(html.count("<polyline") >= 4, "the sweep has no plotted lines")
        # Shards of a sweep are split by (point, trial) and merge into the single run.
        files = []
        for k in (1, 2, 3, 4):
            path = os.path.join(folder, f"sweep{k}.json")
            experiment_json(marie, *args, "--shard", f"{k}/4", "--output", path)
            files.append(path)
        merged = run(marie, "experiment", "merge", *files, "--format", "json")
        check(merged.returncode == 0, f"merge: {merged.stderr.strip()}")
        strip = lambda d: [{n: {k: v for k, v in s.items() if k not in TIMING_KEYS}
                            for n, s in p["strategies"].items()} for p in d["points"]]
        check(strip(json.loads(merged.stdout)) == strip(summary), "merged sweep differs")
        listing = run(marie, "experiment", "--list-parameters", "--world", "hallway")
        check(listing.returncode == 0 and "look_ahead" in listing.stdout and "0.75" in listing.stdout,
              f"--list-parameters: {listing.stdout!r}")
        for bad, needle in ((["--set", "wheel_count=3"], "wheel_count"),
                            (["--set", "look_ahead=fast"], "look_ahead"),
                            (["--set", "look_ahead=0.5", "--set", "look_ahead=0.6"], "twice"),
                            (["--set", "look_ahead="], "empty")):
            result = run(marie, "experiment", PLAN, "--world", "hallway", "--trials", "1", *bad)
            check(result.returncode in (2, 3) and needle in result.stderr,
                  f"{bad}: exit {result.returncode} {result.stderr.strip()!r}")
        world_file = run(marie, "experiment", QUICKSTART, "--world", QUICKSTART_WORLD, "--trials",
                         "1", "--set", "x=1")
        check(world_file.returncode == 2 and "takes none" in world_file.stderr,
              f".world with --set: {world_file.stderr.strip()!r}")
    return "6 points, report with plots, 4 shards merged"


def case_shard_auto(marie):
    """--shard auto from a Slurm array's and a Kubernetes Indexed Job's environment."""
    base = ("experiment", QUICKSTART, "--world", QUICKSTART_WORLD, "--trials", "6",
            "--planner", "marie2001")
    clean = {k: v for k, v in os.environ.items()
             if not k.startswith("SLURM_") and k != "JOB_COMPLETION_INDEX"}

    def shard_of(env, spec="auto"):
        with tempfile.TemporaryDirectory() as folder:
            path = os.path.join(folder, "s.json")
            result = subprocess.run([marie, *base, "--shard", spec, "--output", path],
                                    capture_output=True, text=True, timeout=60,
                                    env=dict(clean, **env))
            if result.returncode != 0:
                return result.returncode, result.stderr
            with open(path, encoding="utf-8") as f:
                return 0, json.load(f)["shard"]
    slurm = {"SLURM_ARRAY_TASK_ID": "7", "SLURM_ARRAY_TASK_MIN": "5", "SLURM_ARRAY_TASK_MAX": "8",
             "SLURM_ARRAY_TASK_COUNT": "4", "SLURM_ARRAY_TASK_STEP": "1"}
    check(shard_of(slurm) == (0, [3, 4]), f"slurm 5-8, task 7: {shard_of(slurm)}")
    stepped = dict(slurm, SLURM_ARRAY_TASK_ID="9", SLURM_ARRAY_TASK_MIN="1",
                   SLURM_ARRAY_TASK_MAX="9", SLURM_ARRAY_TASK_COUNT="5", SLURM_ARRAY_TASK_STEP="2")
    check(shard_of(stepped) == (0, [5, 5]), f"slurm 1-9:2, task 9: {shard_of(stepped)}")
    listed = dict(slurm, SLURM_ARRAY_TASK_MAX="11", SLURM_ARRAY_TASK_COUNT="3")
    status, message = shard_of(listed)
    check(status == 2 and "not one range" in message, f"--array=5,7,11: {message!r}")
    check(shard_of({"JOB_COMPLETION_INDEX": "0"}, "auto/3") == (0, [1, 3]), "kubernetes index 0")
    status, message = shard_of({"JOB_COMPLETION_INDEX": "1"})
    check(status == 2 and "auto/N" in message, f"kubernetes without N: {message!r}")
    status, message = shard_of({"JOB_COMPLETION_INDEX": "3"}, "auto/3")
    check(status == 2 and "beyond" in message, f"kubernetes index 3 of 3: {message!r}")
    status, message = shard_of({})
    check(status == 2 and "SLURM_ARRAY_TASK_ID" in message, f"no scheduler: {message!r}")
    return "slurm ranges and steps, kubernetes with its count, and the errors"


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    marie = os.path.abspath(sys.argv[1])
    passed = failed = 0
    for case in (case_any_plan_and_world, case_exec_world_seeds, case_protocol_docs_world,
                 case_sweep, case_shard_auto):
        try:
            note = case(marie)
            print(f"PASS {case.__name__}: {note}")
            passed += 1
        except (AssertionError, subprocess.TimeoutExpired, json.JSONDecodeError, OSError) as e:
            print(f"FAIL {case.__name__}: {e}")
            failed += 1
    print(f"{passed} passed, {failed} failed")
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
