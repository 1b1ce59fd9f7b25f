#!/usr/bin/env python3
"""`marie experiment` end to end: a 50-trial run of the hallway example checked
against loose bounds, shards merged back into the single run's summary, the
HTML report, `marie run --svg`, and the usage errors.

Usage: python3 tests/suites/experiment.py PATH/TO/marie   (from the repo root)
"""
import json
import os
import subprocess
import sys
import tempfile

PLAN = "examples/hallway/hallway.plan"
TIMING_KEYS = ("planner_time_s", "wall_time_s")


def run(marie, *args, timeout=120):
    return subprocess.run([marie, *args], capture_output=True, text=True, timeout=timeout)


def experiment_json(marie, *args):
    result = run(marie, "experiment", PLAN, "--world", "hallway", "--format", "json", *args)
    if result.returncode != 0:
        raise AssertionError(f"exit {result.returncode}: {result.stderr.strip()}")
    return json.loads(result.stdout)


def without_timing(summary):
    return {name: {k: v for k, v in s.items() if k not in TIMING_KEYS}
            for name, s in summary["strategies"].items()}


def check(condition, message):
    if not condition:
        raise AssertionError(message)


def case_fifty_trials(marie):
    summary = experiment_json(marie, "--trials", "50", "--planner", "none,marie2001", "--seed", "1")
    check(list(summary) == ["strategies"], f"top-level keys {list(summary)}")
    strategies = summary["strategies"]
    check(list(strategies) == ["none", "marie2001"], f"strategies {list(strategies)}")
    for name, s in strategies.items():
        for key in ("trials", "successes", "success_rate", "success_ci95", "failures_by_region",
                    "failures_by_node", "success_classes", "picks", "useless_picks",
                    "useless_pick_share", "useless_time_s", "median_mission_time_s",
                    "planner_time_s", "wall_time_s"):
            check(key in s, f"{name}: no `{key}`")
        check(s["trials"] == 50, f"{name}: {s['trials']} trials")
        low, high = s["success_ci95"]
        check(0 <= low <= s["success_rate"] <= high <= 1, f"{name}: interval {low}..{high}")
        failures = s["trials"] - s["successes"]
        check(sum(s["failures_by_node"].values()) == failures, f"{name}: failures by node")
        check(sum(s["failures_by_region"].values()) == failures, f"{name}: failures by region")
        check(sum(s["success_classes"].values()) == s["successes"], f"{name}: success classes")
        check(0 <= s["useless_picks"] <= s["picks"], f"{name}: useless picks")
    none, paper = strategies["none"], strategies["marie2001"]
    # Loose bounds on what the models give (docs/experiment.md has the
    # measured figures): the off-line planner almost never arrives, the
    # on-line planner makes most runs arrive, some of its picks are useless,
    # its failures are mostly at the first turn, and a success takes a
    # minute or two of simulated time.
    check(none["success_rate"] <= 0.2, f"none succeeded {none['success_rate']:.2f}")
    check(none["picks"] == 0, "the off-line planner picked macros")
    check(none["success_classes"]["none"] == none["successes"], "none has repaired successes")
    check(paper["picks"] > 0, "marie2001 never picked a macro")
    check(paper["success_rate"] >= 0.5, f"marie2001 succeeded {paper['success_rate']:.2f}")
    check(0.2 <= paper["useless_pick_share"] <= 0.8,
          f"marie2001 useless picks {paper['useless_pick_share']:.2f}")
    failures = paper["trials"] - paper["successes"]
    check(paper["failures_by_region"].get("first_turn", 0) >= failures / 2,
          f"marie2001 failures by region {paper['failures_by_region']}")
    check(60 <= paper["median_mission_time_s"] <= 200,
          f"marie2001 median time {paper['median_mission_time_s']}")
    regions = {"start_room", "first_turn", "hallway", "hall", "outside"}
    for name, s in strategies.items():
        check(set(s["failures_by_region"]) <= regions, f"{name}: regions {list(s['failures_by_region'])}")
        check(all(node.startswith("hallway_test") for node in s["failures_by_node"]),
              f"{name}: failure nodes outside the mission")
    return (f"none {none['success_rate']:.0%}, marie2001 {paper['success_rate']:.0%} "
            f"(median {paper['median_mission_time_s']:.0f} s)")


def case_shards_merge(marie):
    with tempfile.TemporaryDirectory() as folder:
        args = ("--trials", "6", "--planner", "marie2001,regress", "--seed", "3")
        single = experiment_json(marie, *args, "--jobs", "2")
        files = []
        for k in (1, 2):
            path = os.path.join(folder, f"shard{k}.json")
            experiment_json(marie, *args, "--shard", f"{k}/2", "--output", path, "--jobs", "1")
            files.append(path)
        merged = run(marie, "experiment", "merge", *files, "--format", "json")
        check(merged.returncode == 0, f"merge exit {merged.returncode}: {merged.stderr.strip()}")
        check(without_timing(json.loads(merged.stdout)) == without_timing(single),
              "merged shards differ from the single run")
        partial = run(marie, "experiment", "merge", files[0], "--format", "json")
        check(partial.returncode == 0 and "missing" in partial.stderr, "a missing shard is not reported")
        twice = run(marie, "experiment", "merge", files[0], files[0])
        check(twice.returncode == 2 and "twice" in twice.stderr, "a shard given twice is accepted")
    return "2 shards of 6 trials merge into the single run"


def case_report(marie):
    with tempfile.TemporaryDirectory() as folder:
        result = run(marie, "experiment", PLAN, "--world", "hallway", "--trials", "4",
                     "--planner", "none,marie2001", "--report", folder)
        check(result.returncode == 0, f"exit {result.returncode}: {result.stderr.strip()}")
        html = open(os.path.join(folder, "index.html"), encoding="utf-8").read()
        check(html.count("<svg") >= 3, "expected the comparison chart and a map per strategy")
        check("first_turn" in html and "<polyline" in html, "the map has no regions or paths")
        check("src=" not in html and "href=" not in html, "the report refers to external files")
        svg = os.path.join(folder, "run.svg")
        result = run(marie, "run", PLAN, "--world", "hallway", "--seed", "2", "-q", "--svg", svg)
        check(result.returncode in (0, 1), f"run --svg exit {result.returncode}: {result.stderr.strip()}")
        picture = open(svg, encoding="utf-8").read()
        check(picture.startswith("<svg") and picture.count("<polyline") == 2, "true and estimated paths")
        no_map = run(marie, "run", PLAN, "-q", "--svg", svg)
        check(no_map.returncode == 2 and "hallway" in no_map.stderr, "--svg without the hallway world")
    return f"report {len(html) // 1024} KiB, run picture {len(picture) // 1024} KiB"


def case_usage_errors(marie):
    for args, needle in ((["--shard", "3/2"], "--shard"),
                         (["--shard", "x"], "--shard"),
                         (["--planner", "fastest"], "fastest"),
                         (["--max-time", "soon"], "--max-time")):
        result = run(marie, "experiment", PLAN, "--world", "hallway", "--trials", "1", *args)
        check(result.returncode == 2, f"{args}: exit {result.returncode}")
        check(needle in result.stderr, f"{args}: message {result.stderr.strip()!r}")
    missing = run(marie, "experiment", "no/such.plan", "--trials", "1")
    check(missing.returncode == 2, f"missing plan: exit {missing.returncode}")
    world = run(marie, "experiment", PLAN, "--world", "nowhere", "--trials", "1")
    check(world.returncode == 3 and "nowhere" in world.stderr, f"unknown world: exit {world.returncode}")
    return "bad --shard, --planner, --max-time, plan and world"


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    marie = os.path.abspath(sys.argv[1])
    passed = failed = 0
    for case in (case_fifty_trials, case_shards_merge, case_report, case_usage_errors):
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
