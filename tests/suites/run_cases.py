#!/usr/bin/env python3
"""Runs the plan cases under tests/cases against a marie binary.

usage: run_cases.py MARIE [CASE_DIR ...]

Each case is a folder with case.plan, optionally case.world (and files the
plan imports), and expect.txt in the conformance format:

    mode: run | check          (run is the default)
    args: --planner first      (extra arguments)
    exit: 0 | 1 | nonzero
    events:                    (run mode: every start/success/skip/failure/
    start m @0                  replan/replan_failed/planner_wait/mission event,
                                in order; a replan answered by a choice
                                prepared ahead ends in `prepared`;
    failure m/drive during      `@SECONDS` also checks the event's time;
    replan_failed m off         a third word checks a replan_failed's `why`;
                                a replan or replan_failed line may end with
                                KEY=VALUE words, each checked against the event:
                                a list as a,b (blocked: macro:lit+lit), - absent)
    flags: a=true b=false      (final flag values)
    diag: error 7:12 word|alt  (check mode: severity, line:column, a word of
                                the message; line or column may be *)
"""
import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
CASES = os.path.join(os.path.dirname(HERE), "cases")
TRACED = {"start", "success", "skip", "failure", "replan", "replan_failed", "mission",
          "planner_wait"}


def read_expectation(path):
    want = {"mode": "run", "args": [], "exit": "0", "events": [], "flags": {}, "diags": []}
    section = None
    with open(path, encoding="utf-8") as f:
        for raw in f:
            line = raw.strip()
            if not line or line.startswith("#"):
                continue
            key, colon, value = line.partition(":")
            if colon and key in ("mode", "args", "exit", "events", "flags", "diag"):
                value = value.strip()
                section = key
                if key == "args":
                    want["args"] = value.split()
                elif key == "flags":
                    want["flags"] = {k: v == "true" for k, _, v in (p.partition("=") for p in value.split())}
                elif key == "diag":
                    severity, where, word = value.split(None, 2)
                    line_no, column = where.split(":")
                    want["diags"].append((severity, line_no, column, word.split("|")))
                elif key in ("mode", "exit"):
                    want[key] = value
                continue
            if section == "events":
                want["events"].append(" ".join(line.split()))
    return want


def describe(event):
    kind = event["event"]
    if kind == "failure":
        return f"failure {event['node']} {event['reason']}"
    if kind == "replan":
        prepared = " prepared" if event.get("prepared") else ""
        return f"replan {event['node']} {event['macro']} {event['step']}{prepared}"
    if kind == "planner_wait":
        return f"planner_wait {event['node']} {event['reason']}"
    if kind == "replan_failed":
        return f"replan_failed {event['node']}"
    if kind == "mission":
        return f"mission {event['outcome']}"
    return f"{kind} {event['node']}"


def field_text(value):
    """An event's key as a case writes it: lists joined by commas, a blocked
    macro as macro:lit+lit, - when absent."""
    if value is None:
        return "-"
    if isinstance(value, list):
        return ",".join(f"{v['macro']}:{'+'.join(v['unmet'])}" if isinstance(v, dict) else str(v)
                        for v in value)
    return str(value)


def fields_match(event, words):
    """The KEY=VALUE words of an expected line that the event does not match."""
    wrong = []
    for word in words:
        key, _, value = word.partition("=")
        got = field_text(event.get(key))
        if got != value:
            wrong.append(f"{key}={got}")
    return wrong


def exit_matches(want, got):
    return got != 0 if want == "nonzero" else got == int(want)


def check_case(marie, case):
    want = read_expectation(os.path.join(case, "expect.txt"))
    plan = os.path.join(case, "case.plan")
    if want["mode"] == "check":
        proc = subprocess.run([marie, "check", "--format", "json", plan] + want["args"],
                              capture_output=True, text=True, timeout=60)
        problems = [] if exit_matches(want["exit"], proc.returncode) else [
            f"exit {proc.returncode}, expected {want['exit']}"]
        try:
            diags = json.loads(proc.stdout)["diagnostics"]
        except (ValueError, KeyError):
            return problems + [f"no JSON diagnostics on stdout: {proc.stdout[:200]!r}"]
        for severity, line_no, column, words in want["diags"]:
            def fits(d):
                return (d.get("severity") == severity
                        and line_no in ("*", str(d.get("line")))
                        and column in ("*", str(d.get("column")))
                        and any(w.lower() in d.get("message", "").lower() for w in words))
            if not any(fits(d) for d in diags):
                got = "; ".join(f"{d.get('severity')} {d.get('line')}:{d.get('column')} {d.get('message')}"
                                for d in diags)
                problems.append(f"no {severity} at {line_no}:{column} mentioning {'|'.join(words)} (got: {got})")
        return problems

    with tempfile.TemporaryDirectory() as tmp:
        trace = os.path.join(tmp, "trace.jsonl")
        command = [marie, "run", plan, "--quiet", "--trace", trace] + want["args"]
        world = os.path.join(case, "case.world")
        if os.path.exists(world):
            command += ["--world", world]
        proc = subprocess.run(command, capture_output=True, text=True, timeout=60)
        problems = [] if exit_matches(want["exit"], proc.returncode) else [
            f"exit {proc.returncode}, expected {want['exit']} (stderr: {proc.stderr[-400:]})"]
        if not os.path.exists(trace):
            return problems + ["no trace written"]
        with open(trace, encoding="utf-8") as f:
            events = [json.loads(line) for line in f if line.strip()]
    shown = [e for e in events if e["event"] in TRACED]
    if want["events"]:
        for i in range(max(len(shown), len(want["events"]))):
            got = describe(shown[i]) if i < len(shown) else "(end of trace)"
            expected = want["events"][i] if i < len(want["events"]) else "(end of expectation)"
            text, _, at = expected.partition(" @")
            words = text.split()
            fields = [w for w in words if "=" in w]
            text = " ".join(w for w in words if "=" not in w)
            # `replan_failed NODE WHY` also checks the event's `why`.
            if i < len(shown) and shown[i]["event"] == "replan_failed" and len(text.split()) == 3:
                got = f"{got} {shown[i].get('why')}"
            wrong = fields_match(shown[i], fields) if i < len(shown) else []
            if wrong:
                problems.append(f"event {i + 1}: got {' '.join(wrong)}, expected `{expected}`")
                break
            if got != text or (at and abs(shown[i]["t"] - float(at)) > 1e-9):
                when = f" @{shown[i]['t']}" if i < len(shown) else ""
                problems.append(f"event {i + 1}: got `{got}{when}`, expected `{expected}`")
                break
    final = next((e for e in events if e["event"] == "mission"), {}).get("flags", {})
    for name, value in want["flags"].items():
        if final.get(name) != value:
            problems.append(f"flag {name}: got {final.get(name)}, expected {value}")
    return problems


def main():
    if len(sys.argv) < 2:
        print(__doc__)
        return 2
    marie = os.path.abspath(sys.argv[1])
    cases = sys.argv[2:] or sorted(os.path.join(CASES, d) for d in os.listdir(CASES)
                                   if os.path.isfile(os.path.join(CASES, d, "expect.txt")))
    passed = failed = 0
    for case in cases:
        try:
            problems = check_case(marie, case)
        except (subprocess.TimeoutExpired, OSError, ValueError) as error:
            problems = [f"{type(error).__name__}: {error}"]
        name = os.path.basename(os.path.normpath(case))
        if problems:
            failed += 1
            print(f"FAIL {name}: " + " | ".join(problems))
        else:
            passed += 1
            print(f"ok   {name}")
    print(f"{passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
