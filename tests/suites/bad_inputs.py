#!/usr/bin/env python3
"""Robustness suite: `marie check` on broken inputs must fail cleanly.

usage: bad_inputs.py MARIE

Runs `marie check` on every file of tests/bad_inputs (truncated files, random
bytes, invalid UTF-8, an import of a directory or of a missing file, a world
with garbage, ...) and on cases generated here in a temporary folder (nodes
nested 10,000 deep, a 50 MB file). Each run must end within its timeout, by
itself (no signal), with exit status 1 and at least one diagnostic in the
`file:line:col: error:` form on stderr; where the case names the diagnostic
code it expects, that code must be among them.
"""
import os
import re
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
CASES = os.path.join(os.path.dirname(HERE), "bad_inputs")
TIMEOUT_SECONDS = 60  # generous: CI machines are often loaded
DIAGNOSTIC = re.compile(r"^(?P<file>[^\n:]+):(?P<line>\d+):(?P<col>\d+): error: .*\[(?P<code>[EW]\d{4})\]$",
                        re.MULTILINE)

# The code each committed case must report (cases not listed need only fail cleanly).
EXPECTED_CODES = {
    "truncated_mission.plan": "E0101",
    "truncated_operation.plan": "E0101",
    "truncated_world.world": "E0101",
    "truncated_keyword.plan": "E0101",
    "world_garbage.world": "E0101",
    "import_directory.plan": "E0202",
    "import_missing.plan": "E0201",
    "unterminated_comment.plan": "E0103",
    "unterminated_string.plan": "E0104",
    "reserved_word.plan": "E0105",
    "integer_out_of_range.plan": "E0106",
    "garbage.macro": "E0101",
    "invalid_utf8.plan": "E0003",
    "nul_byte.plan": "E0004",
    "random_bytes.plan": "E0003",
    "utf8_cut_at_end.plan": "E0003",
    "deep_nesting.plan": "E0102",
    "too_large.plan": "E0002",
}


def generate(folder):
    """Writes the cases too large to commit; returns their paths."""
    paths = []
    depth = 10000
    deep = os.path.join(folder, "deep_nesting.plan")
    with open(deep, "w", encoding="utf-8") as f:
        f.write("flags { done }\noperation op();\nmission m {\n")
        f.write("and {\n" * depth)
        f.write("simple op();\n")
        f.write("}\n" * depth)
        f.write("}\n")
    paths.append(deep)

    large = os.path.join(folder, "too_large.plan")
    leaf = "  simple op() { turn_on: done; }  // a leaf among very many\n"
    count = (80 << 20) // len(leaf) + 1
    with open(large, "w", encoding="utf-8") as f:
        f.write("flags { done }\noperation op();\nmission m {\n")
        f.write(leaf * count)
        f.write("}\n")
    paths.append(large)
    return paths


def committed_cases():
    return sorted(os.path.join(CASES, name) for name in os.listdir(CASES)
                  if os.path.isfile(os.path.join(CASES, name)))


def run_case(marie, path):
    """Returns None when the case passes, else what went wrong."""
    try:
        result = subprocess.run([marie, "check", path], capture_output=True, timeout=TIMEOUT_SECONDS)
    except subprocess.TimeoutExpired:
        return f"no answer within {TIMEOUT_SECONDS} s"
    stderr = result.stderr.decode("utf-8", errors="replace")
    if result.returncode < 0:
        return f"killed by signal {-result.returncode}\n{stderr[-2000:]}"
    if result.returncode != 1:
        return f"exit status {result.returncode}, expected 1\n{stderr[-2000:]}"
    found = list(DIAGNOSTIC.finditer(stderr))
    if not found:
        return f"no `file:line:col: error: ... [code]` diagnostic on stderr:\n{stderr[-2000:]}"
    want = EXPECTED_CODES.get(os.path.basename(path))
    if want and want not in {m.group("code") for m in found}:
        codes = ", ".join(sorted({m.group("code") for m in found}))
        return f"expected a {want} diagnostic, found {codes}:\n{stderr[-2000:]}"
    return None


def main():
    if len(sys.argv) != 2:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    marie = os.path.abspath(sys.argv[1])
    passed = failed = 0
    with tempfile.TemporaryDirectory(prefix="marie-bad-inputs-") as folder:
        for path in committed_cases() + generate(folder):
            problem = run_case(marie, path)
            name = os.path.basename(path)
            if problem is None:
                passed += 1
                print(f"PASS {name}")
            else:
                failed += 1
                print(f"FAIL {name}: {problem}")
    print(f"{passed} passed, {failed} failed")
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
