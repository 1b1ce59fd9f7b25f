#!/usr/bin/env python3
"""`marie fmt` on every source file of the project: the output is a fixed point.

usage: fmt_roundtrip.py MARIE_BINARY   (run from the repository root)

For each .plan, .macro and .world file under examples/, stdlib_macros/ and
../shared/conformance (when present), found when the suite runs:
  - `marie fmt FILE` succeeds, and formatting its output again changes nothing;
  - `marie fmt --check` agrees: silent and 0 for formatted text, the file's
    name and 1 for a file that would change;
  - standard input gives the same text, and `-i` rewrites a copy to it.
A file with a syntax error must be refused by every mode, left untouched,
with its diagnostic on stderr. Prints one line per file, then 'N passed, N failed'.
"""
import os
import shutil
import subprocess
import sys
import tempfile

FOLDERS = ["examples", "stdlib_macros", os.path.join("..", "shared", "conformance")]
EXTENSIONS = (".plan", ".macro", ".world")


def sources():
    found = []
    for folder in FOLDERS:
        for root, _, names in os.walk(folder):
            for name in names:
                if name.endswith(EXTENSIONS):
                    found.append(os.path.join(root, name))
    return sorted(found)


def run(marie, args, stdin=None):
    return subprocess.run([marie, "fmt"] + args, input=stdin, capture_output=True, timeout=60)


def check_file(marie, path, scratch):
    """Returns a list of problems (empty: the case passed) and a note."""
    with open(path, "rb") as f:
        original = f.read()
    first = run(marie, [path])
    copy = os.path.join(scratch, os.path.basename(path))

    if first.returncode != 0:
        # Only a syntax error may stop the formatter, and then every mode refuses.
        problems = []
        if b"error" not in first.stderr:
            problems.append(f"exit {first.returncode} without a diagnostic")
        if first.stdout:
            problems.append("printed text for a file it could not format")
        check = run(marie, ["--check", path])
        if check.returncode == 0:
            problems.append("--check accepts a file that does not parse")
        shutil.copyfile(path, copy)
        in_place = run(marie, ["-i", copy])
        with open(copy, "rb") as f:
            if in_place.returncode == 0 or f.read() != original:
                problems.append("-i touched a file that does not parse")
        return problems, "syntax error, refused"

    formatted = first.stdout
    problems = []
    with open(copy, "wb") as f:
        f.write(formatted)
    second = run(marie, [copy])
    if second.returncode != 0 or second.stdout != formatted:
        problems.append("formatting the output again changes it")
    check_formatted = run(marie, ["--check", copy])
    if check_formatted.returncode != 0 or check_formatted.stdout:
        problems.append("--check rejects the formatter's own output")

    check_original = run(marie, ["--check", path])
    would_change = formatted != original
    if would_change:
        if check_original.returncode != 1 or path not in check_original.stdout.decode():
            problems.append("--check does not report a file that would change")
    elif check_original.returncode != 0 or check_original.stdout:
        problems.append("--check reports a file that is already formatted")

    piped = run(marie, ["-"], stdin=original)
    if piped.returncode != 0 or piped.stdout != formatted:
        problems.append("standard input is formatted differently")

    shutil.copyfile(path, copy)
    in_place = run(marie, ["-i", copy])
    with open(copy, "rb") as f:
        if in_place.returncode != 0 or f.read() != formatted:
            problems.append("-i does not write the formatted text")
    return problems, "would change" if would_change else "already formatted"


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    marie = os.path.abspath(sys.argv[1])
    files = sources()
    passed = failed = 0
    with tempfile.TemporaryDirectory() as scratch:
        for path in files:
            problems, note = check_file(marie, path, scratch)
            if problems:
                failed += 1
                print(f"FAIL {path}: " + "; ".join(problems))
            else:
                passed += 1
                print(f"ok   {path} ({note})")
    if not files:
        print("no source files found: run from the repository root")
        failed += 1
    print(f"{passed} passed, {failed} failed")
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
