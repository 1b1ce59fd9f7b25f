#!/usr/bin/env python3
"""`marie check` on worlds (docs/reference.md section 4, docs/worlds.md
"Checking a world"): a world named after a plan, or with `--plan`, is checked
against that plan, with the diagnostics `marie run` prints for it; a world
without a plan is refused with exit status 2.

usage: check_worlds.py MARIE
"""
import json
import os
import re
import subprocess
import sys

marie = os.path.abspath(sys.argv[1])
root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PLAN = os.path.join("examples", "quickstart", "delivery.plan")
GOOD_WORLD = os.path.join("examples", "quickstart", "delivery.world")
BROKEN_WORLD = os.path.join("tests", "diagnostics", "worlds", "names.world")
CASE = os.path.join("tests", "cases", "35_world_argument_rules")
ERROR = re.compile(r"^(?P<file>[^\s:]+):(?P<line>\d+):(?P<col>\d+): error: .*\[(?P<code>E\d{4})\]$",
                   re.MULTILINE)
results = []


def check(name, ok, detail=""):
    results.append(ok)
    print(("ok   " if ok else "FAIL ") + name + ("" if ok else f": {detail}"))


def run(*args):
    return subprocess.run([marie, *args], cwd=root, env=dict(os.environ, NO_COLOR="1"),
                          capture_output=True, text=True, timeout=60)


# The plan, then its world: every error of the world, with its place, and exit 1.
checked = run("check", PLAN, BROKEN_WORLD)
errors = [(m["file"], m["code"]) for m in ERROR.finditer(checked.stderr)]
check("`marie check PLAN WORLD` exits 1 on a broken world", checked.returncode == 1,
      f"exit {checked.returncode}")
check("every error of the world is listed at file:line:col",
      errors == [(BROKEN_WORLD, code) for code in
                 ["E0707", "E0701", "E0708", "E0708", "E0702", "E0703", "E0701"]],
      checked.stderr)

# The same text as `marie run` prints for that world, before it refuses to run.
ran = run("run", PLAN, "--world", BROKEN_WORLD, "-q")
check("`marie run` refuses the same world with exit 3", ran.returncode == 3, f"exit {ran.returncode}")
check("`marie check` prints what `marie run` prints", checked.stderr == ran.stderr,
      f"check:\n{checked.stderr}\nrun:\n{ran.stderr}")

# --plan names the plan; the plan's own warnings are not reported.
alone = run("check", "--plan", PLAN, BROKEN_WORLD)
check("`--plan PLAN WORLD` gives the same diagnostics",
      alone.returncode == 1 and alone.stderr == checked.stderr, alone.stderr)

# JSON covers the world's diagnostics, with their places.
as_json = run("check", "--format", "json", "--plan", PLAN, BROKEN_WORLD)
try:
    items = json.loads(as_json.stdout)["diagnostics"]
    places = [(d["file"], d["line"], d["column"], d["code"]) for d in items]
    text_places = [(m["file"], int(m["line"]), int(m["col"]), m["code"])
                   for m in ERROR.finditer(checked.stderr)]
    check("`--format json` lists the world's diagnostics at the same places",
          as_json.returncode == 1 and places == text_places, f"{places} vs {text_places}")
except (ValueError, KeyError) as error:
    check("`--format json` lists the world's diagnostics", False, f"{error}: {as_json.stdout}")

# Each world is checked against the last plan before it; the wrong plan would fail.
pairs = run("check", PLAN, GOOD_WORLD, os.path.join(CASE, "case.plan"),
            os.path.join(CASE, "case.world"))
check("each world is checked against the plan before it", pairs.returncode == 0 and
      pairs.stderr == "", pairs.stderr)
crossed = run("check", os.path.join(CASE, "case.plan"), GOOD_WORLD)
check("a world checked against another plan fails", crossed.returncode == 1 and
      "E0701" in crossed.stderr, crossed.stderr)

# A world without a plan: its form is checked, then a message and exit 2.
no_plan = run("check", GOOD_WORLD, PLAN)
check("a world with no plan before it exits 2 with a message naming --plan",
      no_plan.returncode == 2 and "--plan PLAN" in no_plan.stderr and
      GOOD_WORLD in no_plan.stderr and ERROR.search(no_plan.stderr) is None, no_plan.stderr)

print(f"{results.count(True)} passed, {results.count(False)} failed")
sys.exit(0 if all(results) else 1)
