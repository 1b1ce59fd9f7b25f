#!/usr/bin/env python3
"""The language server's client test: editors/lsp-test drives `marie lsp`
through vscode-languageserver-protocol on Node's built-in test runner.

usage: lsp.py MARIE

Runs `npm ci` in editors/lsp-test when its node_modules is missing, then
`node --test` there with MARIE_BINARY set to MARIE. Prints one line per test
and a final 'N passed, N failed'. Needs node (18 or later) and npm.
"""
import os
import re
import shutil
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PACKAGE = os.path.join(ROOT, "editors", "lsp-test")


def main():
    if len(sys.argv) != 2:
        print("usage: lsp.py MARIE", file=sys.stderr)
        return 2
    marie = os.path.abspath(sys.argv[1])
    if not os.access(marie, os.X_OK):
        print(f"lsp: {marie} is not an executable", file=sys.stderr)
        print("0 passed, 1 failed")
        return 1
    for tool in ("node", "npm"):
        if shutil.which(tool) is None:
            print(f"FAIL setup: `{tool}` is not installed (apt-get install nodejs npm)")
            print("0 passed, 1 failed")
            return 1
    if not os.path.isdir(os.path.join(PACKAGE, "node_modules")):
        install = subprocess.run(["npm", "ci", "--no-audit", "--no-fund"], cwd=PACKAGE,
                                 capture_output=True, text=True)
        if install.returncode != 0:
            print("FAIL setup: npm ci in editors/lsp-test failed")
            print(install.stdout + install.stderr, file=sys.stderr)
            print("0 passed, 1 failed")
            return 1

    env = dict(os.environ, MARIE_BINARY=marie)
    run = subprocess.run(["node", "--test", "--test-reporter=tap"], cwd=PACKAGE, env=env,
                         capture_output=True, text=True, timeout=300)
    passed = failed = 0
    # TAP: `ok 3 - name` / `not ok 3 - name`, nested tests indented. Only
    # the tests themselves count, not the per-file wrappers that hold them.
    for line in run.stdout.splitlines():
        match = re.match(r"^(\s*)(not ok|ok) \d+ - (.*)$", line)
        if not match:
            continue
        name = match.group(3)
        if name.endswith(".test.js") and not match.group(1):
            continue
        if match.group(2) == "ok":
            passed += 1
            print(f"PASS {name}")
        else:
            failed += 1
            print(f"FAIL {name}")
    if run.returncode != 0 and failed == 0:
        failed += 1
        print("FAIL node --test exited with status", run.returncode)
    if failed:
        print(run.stdout[-6000:], file=sys.stderr)
        print(run.stderr[-3000:], file=sys.stderr)
    print(f"{passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
