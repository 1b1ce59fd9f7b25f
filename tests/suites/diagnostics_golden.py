#!/usr/bin/env python3
"""Golden diagnostics: `marie check` on every case of tests/diagnostics/<phase>/
against the expected text output beside it.

usage: diagnostics_golden.py MARIE_BINARY [--update]

A case is a .plan, .macro or .world file directly in a phase folder (files in
subfolders are only imported). Its expectation, <case>.expected, holds what
`marie check <case>` prints on stderr, run from the repository root with a
relative path and NO_COLOR set, followed by a line `exit status: N`. A first
line `// check-args: ...` gives extra arguments; a world's plan is given so
(`// check-args: --plan examples/quickstart/delivery.plan`). `--update`
rewrites every expectation from the current output.

The suite also checks that every code of diagnostics/kinds.def appears in
some expectation, except the exemptions below, each with its reason.
"""
import difflib
import os
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CASES = os.path.join("tests", "diagnostics")
EXTENSIONS = (".plan", ".macro", ".world")

EXEMPT = {
    "cannot_read_file": "needs a file that exists but cannot be read, which git cannot hold; "
                        "compiler_test covers a missing root file",
    "file_too_large": "needs a source over the 64 MB limit; too large to keep in the repository",
    "unknown_world": "a `--world` argument of `marie run`, not a source diagnostic",
    "world_exec_without_command": "a `--world` argument of `marie run`, not a source diagnostic",
    "world_setup_failed": "a world that cannot be set up when a run starts: covered by the "
                          "runtime's tests",
}


def cases():
    root = os.path.join(ROOT, CASES)
    for phase in sorted(os.listdir(root)):
        folder = os.path.join(root, phase)
        if not os.path.isdir(folder):
            continue
        for name in sorted(os.listdir(folder)):
            if name.endswith(EXTENSIONS) and os.path.isfile(os.path.join(folder, name)):
                yield os.path.join(CASES, phase, name)


def extra_args(path):
    with open(os.path.join(ROOT, path), "rb") as f:
        first = f.readline().decode("utf-8", "replace").strip()
    prefix = "// check-args:"
    return first[len(prefix):].split() if first.startswith(prefix) else []


def run(marie, path):
    env = dict(os.environ, NO_COLOR="1")
    proc = subprocess.run([marie, "check", path] + extra_args(path), cwd=ROOT, env=env,
                          capture_output=True, timeout=60)
    text = proc.stderr.decode("utf-8", "replace")
    # The standard macro folder is named absolutely in "searched in" notes.
    for root in {os.path.realpath(ROOT), ROOT}:
        text = text.replace(root + os.sep, "$ROOT/")
    return text + f"exit status: {proc.returncode}\n"


def registered_kinds():
    with open(os.path.join(ROOT, "diagnostics", "kinds.def"), encoding="utf-8") as f:
        return re.findall(r'^MARIE_DIAG\((\w+), "(\w+)"', f.read(), re.M)


def main():
    args = [a for a in sys.argv[1:] if a != "--update"]
    update = "--update" in sys.argv[1:]
    if len(args) != 1:
        print(__doc__)
        return 2
    marie = os.path.abspath(args[0])
    passed = failed = 0
    outputs = []
    for path in cases():
        got = run(marie, path)
        outputs.append(got)
        expected_path = os.path.join(ROOT, os.path.splitext(path)[0] + ".expected")
        if update:
            with open(expected_path, "w", encoding="utf-8") as f:
                f.write(got)
            print(f"updated {path}")
            passed += 1
            continue
        try:
            with open(expected_path, encoding="utf-8") as f:
                want = f.read()
        except FileNotFoundError:
            want = None
        if want == got:
            print(f"ok      {path}")
            passed += 1
        else:
            failed += 1
            print(f"FAILED  {path}")
            if want is None:
                print(f"  no {os.path.relpath(expected_path, ROOT)}; run with --update")
            else:
                for line in difflib.unified_diff(want.splitlines(), got.splitlines(), "expected",
                                                 "got", lineterm=""):
                    print("  " + line)

    # Every registered code appears in some expectation, or is exempt.
    seen = "".join(outputs)
    for name, code in registered_kinds():
        if name in EXEMPT:
            continue
        if f"[{code}]" in seen:
            passed += 1
        else:
            failed += 1
            print(f"FAILED  coverage: `{name}` [{code}] appears in no expected output "
                  f"and is not exempt")
    for name in EXEMPT:
        if name not in {n for n, _ in registered_kinds()}:
            failed += 1
            print(f"FAILED  coverage: exemption `{name}` names no registered diagnostic")
    print(f"{passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
