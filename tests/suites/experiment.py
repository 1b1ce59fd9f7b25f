#!/usr/bin/env python3
"""`marie experiment` end to end: a 50-trial run of the hallway example checked
against loose bounds, marie2001 and regress choosing differently at the same
seeds, shards merged back into the single run's summary, merge
refusing corrupt shards and shards of an edited plan, the HTML report,
`marie run --svg`, and the usage errors.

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
        check(sum(sum(reasons.values()) for reasons in s["failures_by_node"].values()) == failures,
              f"{name}: failures by node")
        check(sum(s["failures_by_region"].values()) == failures, f"{name}: failures by region")
        check(sum(s["success_classes"].values()) == s["successes"], f"{name}: success classes")
        check(0 <= s["useless_picks"] <= s["picks"], f"{name}: useless picks")
        check(sum(m["inserted"] for m in s["macros"].values()) == s["picks"], f"{name}: macros")
        check(sum(m["useless"] for m in s["macros"].values()) == s["useless_picks"],
              f"{name}: useless insertions by macro")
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


def case_strategies_choose_differently(marie):
    # The random step meets real alternatives where the path planner found no
    # path: marie2001 tries any allowed macro, regress only those on a chain
    # to the goal, so the runs of one seed part ways at some picks.
    summary = experiment_json(marie, "--trials", "30", "--planner", "marie2001,regress",
                              "--seed", "5")
    paper, regress = summary["strategies"]["marie2001"], summary["strategies"]["regress"]
    for name, s in (("marie2001", paper), ("regress", regress)):
        for key in ("random_picks", "useless_random_picks", "useless_random_pick_share",
                    "choosing_differently"):
            check(key in s, f"{name}: no `{key}`")
        check(0 <= s["useless_random_picks"] <= min(s["random_picks"], s["useless_picks"]),
              f"{name}: useless random picks {s['useless_random_picks']}")
    check(paper["random_picks"] > 0, "marie2001 made no random picks")
    mine, theirs = paper["choosing_differently"]["regress"], regress["choosing_differently"]["marie2001"]
    check(mine["paired_picks"] > 0 and mine["different"] > 0,
          f"marie2001 and regress chose alike: {mine}")
    check(mine["paired_picks"] == theirs["paired_picks"] and mine["different"] == theirs["different"],
          f"the pairing is not symmetric: {mine} against {theirs}")
    # One rule for both: the random step's extra choices cost marie2001
    # useless picks that regress does not make.
    check(regress["useless_pick_share"] < paper["useless_pick_share"],
          f"useless shares {paper['useless_pick_share']:.2f} and {regress['useless_pick_share']:.2f}")
    return (f"{mine['different']} of {mine['paired_picks']} paired picks differ; useless "
            f"{paper['useless_pick_share']:.0%} against {regress['useless_pick_share']:.0%}")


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


QUICKSTART = "examples/quickstart/delivery.plan"
QUICKSTART_WORLD = "examples/quickstart/delivery.world"


def shard_files(marie, folder, plan=QUICKSTART, trials=6, shards=2, name="shard"):
    """Runs `shards` shards of a quick experiment; their paths."""
    files = []
    for k in range(1, shards + 1):
        path = os.path.join(folder, f"{name}{k}.json")
        result = run(marie, "experiment", plan, "--world", QUICKSTART_WORLD, "--trials", str(trials),
                     "--planner", "marie2001,none", "--shard", f"{k}/{shards}", "--output", path)
        check(result.returncode == 0, f"shard {k}: exit {result.returncode}: {result.stderr.strip()}")
        files.append(path)
    return files


def edited(path, folder, name, change):
    """A copy of the shard file at `path`, changed by `change(document)`."""
    with open(path, encoding="utf-8") as f:
        document = json.load(f)
    change(document)
    copy = os.path.join(folder, name)
    with open(copy, "w", encoding="utf-8") as f:
        json.dump(document, f)
    return copy


def refused(marie, files, *needles):
    result = run(marie, "experiment", "merge", *files)
    check(result.returncode == 2, f"exit {result.returncode} for {needles}: {result.stderr.strip()!r}")
    for needle in needles:
        check(needle in result.stderr, f"no {needle!r} in {result.stderr.strip()!r}")
    for leak in ("exception", "type_error", "out_of_range", "parse_error"):
        check(leak not in result.stderr, f"library text: {result.stderr.strip()!r}")
    return result


def case_merge_refuses_corrupt_shards(marie):
    with tempfile.TemporaryDirectory() as folder:
        first, second = shard_files(marie, folder)
        good = run(marie, "experiment", "merge", first, second)
        check(good.returncode == 0, f"merge exit {good.returncode}: {good.stderr.strip()}")

        def drop_trial(d):
            d["records"] = [r for r in d["records"]
                            if not (r["trial"] == 2 and r["strategy"] == "marie2001")]
        refused(marie, [edited(first, folder, "missing.json", drop_trial), second],
                "trial 2 of `marie2001` is missing from", "missing.json")

        def double_trial(d):
            d["records"].append(dict(d["records"][0]))
        doubled = edited(first, folder, "doubled.json", double_trial)
        refused(marie, [doubled, second], "trial 0 of", "appears twice in", "doubled.json")
        refused(marie, [first, edited(first, folder, "again.json", lambda d: None)],
                "shard 1/2 is given twice", "again.json")

        def phantom(d):
            d["records"][1]["strategy"] = "phantom"
        refused(marie, [edited(first, folder, "phantom.json", phantom), second], "`phantom`")

        def huge_time(d):
            d["records"][0]["mission_time_ms"] = 2**63 - 1
        refused(marie, [edited(first, folder, "huge.json", huge_time), second], "mission_time_ms",
                "huge.json")
        for key, value, needle in (("picks", -1, "`picks` is -1"),
                                   ("trial", 1.5, "`trial` must be a whole number"),
                                   ("useless_picks", 2**40, "beyond `picks`"),
                                   ("random_picks", 2**40, "beyond `picks`"),
                                   ("choices", [["m/n", "x"]] * 3, "`choices` must be"),
                                   ("planner_s", -3.0, "`planner_s` is -3.0"),
                                   ("seed", 12345, "the seed of trial 0")):
            def bad(d, key=key, value=value):
                d["records"][0][key] = value
            refused(marie, [edited(first, folder, f"bad_{key}.json", bad), second], needle)

        def many_shards(d):
            d["shard"] = [1, 4294967297]
        refused(marie, [edited(first, folder, "split.json", many_shards)], "`shard` is 4294967297")
        not_json = os.path.join(folder, "garbage.json")
        with open(not_json, "wb") as f:
            f.write(b'{"marie_experiment_shard": 1, "plan": "\xff\xfe')
        refused(marie, [not_json], "garbage.json", "not a JSON document")
    return "missing, doubled, phantom, huge, negative, fractional, split and non-JSON refused"


def case_merge_compares_plans_by_content(marie):
    with tempfile.TemporaryDirectory() as folder:
        plan = os.path.join(folder, "delivery.plan")
        source = open(QUICKSTART, encoding="utf-8").read()
        with open(plan, "w", encoding="utf-8") as f:
            f.write(source)
        first = shard_files(marie, folder, plan=plan, shards=2, name="before")[0]
        # A comment changes nothing that runs: the shards still merge.
        with open(plan, "w", encoding="utf-8") as f:
            f.write("// reworded\n" + source)
        same = shard_files(marie, folder, plan=plan, shards=2, name="comment")[1]
        result = run(marie, "experiment", "merge", first, same)
        check(result.returncode == 0, f"a comment broke the merge: {result.stderr.strip()}")
        check("max_replans: 8" in source, "the quickstart plan changed: update this test")
        with open(plan, "w", encoding="utf-8") as f:
            f.write(source.replace("max_replans: 8", "max_replans: 3"))
        after = shard_files(marie, folder, plan=plan, shards=2, name="after")[1]
        refused(marie, [first, after], "before1.json", "after2.json", "different plans")
    return "an edited plan is refused, a reworded comment is not"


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
                         (["--max-time", "soon"], "--max-time"),
                         (["--shard", "1/2"], "--trials"),
                         (["--shard", "1/4294967297"], "--shard")):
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
    for case in (case_fifty_trials, case_strategies_choose_differently, case_shards_merge, case_merge_refuses_corrupt_shards,
                 case_merge_compares_plans_by_content, case_report, case_usage_errors):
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
