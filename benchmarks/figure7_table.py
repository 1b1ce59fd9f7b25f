#!/usr/bin/env python3
"""The paper's Figure 7 from `marie experiment` (docs/experiment.md,
"Measured"): runs the hallway example with none, marie2001 and regress at one
seed and prints the table of docs/experiment.md as Markdown, then each target
of the hallway experiment with the figure that meets it or misses it.

Not run by ctest. Usage (from the repository root, with a release build):
  benchmarks/figure7_table.py build/release/marie [--trials 1000] [--seed 0]
Exits 1 when a target is missed."""
import argparse
import json
import subprocess
import sys

PLAN = "examples/hallway/hallway.plan"


def percent(part, whole):
    return 100 * part / whole if whole else 0.0


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("marie")
    parser.add_argument("--trials", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    command = [args.marie, "experiment", PLAN, "--world", "hallway", "--trials",
               str(args.trials), "--planner", "none,marie2001,regress", "--seed", str(args.seed),
               "--format", "json"]
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        sys.exit(f"marie experiment exited {result.returncode}: {result.stderr.strip()}")
    strategies = json.loads(result.stdout)["strategies"]

    print(f"`{' '.join(command[1:])}`\n")
    print("| strategy | success [95 % CI] | failures at `first_turn` | retry only | "
          "step by step only | both | useless picks | useless random picks | "
          "choosing unlike the other | median time (successes) | useless time |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    others = {"marie2001": "regress", "regress": "marie2001"}
    for name, s in strategies.items():
        low, high = s["success_ci95"]
        first_turn = s["failures_by_region"].get("first_turn", 0)
        classes = s["success_classes"]
        picks = s["picks"]
        useless = (f"{s['useless_pick_share']:.1%} ({s['useless_picks']:,} of {picks:,})"
                   if picks else "- (0 picks)")
        random_share = (f"{s['useless_random_pick_share']:.1%} ({s['useless_random_picks']:,} of "
                        f"{s['random_picks']:,})" if s["random_picks"] else "-")
        other = others.get(name)
        differ = "-"
        if other in s["choosing_differently"]:
            c = s["choosing_differently"][other]
            differ = f"{c['share']:.1%} ({c['different']:,} of {c['paired_picks']:,})"
        median = s["median_mission_time_s"]
        print(f"| `{name}` | {s['success_rate']:.1%} [{100 * low:.1f}, {100 * high:.1f}] | "
              f"{percent(first_turn, s['failures']):.1f} % ({first_turn} of {s['failures']}) | "
              f"{classes['retry']} | {classes['step_by_step']} | {classes['both']} | {useless} | "
              f"{random_share} | {differ} | "
              f"{'-' if median is None else f'{median:.1f} s'} | {s['useless_time_share']:.1%} |")

    none, paper, regress = strategies["none"], strategies["marie2001"], strategies["regress"]
    successes = paper["successes"]
    classes = paper["success_classes"]
    retry = classes["retry"] + classes["both"]
    step = classes["step_by_step"] + classes["both"]
    difference = paper["choosing_differently"]["regress"]["share"]
    targets = [
        ("none succeeds in at most 5 %", none["success_rate"] <= 0.05,
         f"{none['success_rate']:.1%}"),
        ("marie2001 succeeds in 55-85 %", 0.55 <= paper["success_rate"] <= 0.85,
         f"{paper['success_rate']:.1%}"),
        ("at least 70 % of its failures at the first turn",
         paper["failures_by_region"].get("first_turn", 0) >= 0.7 * paper["failures"],
         f"{percent(paper['failures_by_region'].get('first_turn', 0), paper['failures']):.1f} %"),
        ("retry in at least 10 % of its successes", retry >= 0.1 * successes,
         f"{percent(retry, successes):.1f} %"),
        ("step by step in at least 10 % of its successes", step >= 0.1 * successes,
         f"{percent(step, successes):.1f} %"),
        ("its median mission time 80-150 s", 80 <= (paper["median_mission_time_s"] or 0) <= 150,
         f"{paper['median_mission_time_s']} s"),
        ("its useless time under 10 %", paper["useless_time_share"] < 0.10,
         f"{paper['useless_time_share']:.1%}"),
        ("its useless share of picks 35-65 %", 0.35 <= paper["useless_pick_share"] <= 0.65,
         f"{paper['useless_pick_share']:.1%}"),
        ("regress's useless share at most 0.6 of it",
         regress["useless_pick_share"] <= 0.6 * paper["useless_pick_share"],
         f"{regress['useless_pick_share'] / paper['useless_pick_share']:.3f} of it"),
        ("regress's success rate no more than 3 points lower",
         regress["success_rate"] >= paper["success_rate"] - 0.03,
         f"{100 * (regress['success_rate'] - paper['success_rate']):+.1f} points"),
        ("the two choosing differently in a fifth of the paired picks or more", difference >= 0.2,
         f"{difference:.1%}"),
    ]
    print()
    missed = 0
    for what, met, figure in targets:
        print(f"- {'met' if met else 'MISSED'}: {what}: {figure}")
        missed += not met
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
