#!/usr/bin/env python3
"""Runs the language reference's shared conformance cases (../shared/conformance
beside the checkout) with their own runner.

usage: shared_conformance.py MARIE

Missing cases are a failure, not a pass: a checkout without ../shared would
otherwise report success having tested nothing. To skip the suite on purpose
(a machine without shared/, whose copies of the cases in tests/cases are run
by the run_cases suite), set MARIE_SKIP_SHARED=1."""
import os
import subprocess
import sys

root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
runner = os.path.join(os.path.dirname(root), "shared", "conformance", "run.py")
if len(sys.argv) != 2:
    sys.exit("usage: shared_conformance.py MARIE")
if not os.path.exists(runner):
    if os.environ.get("MARIE_SKIP_SHARED") == "1":
        print(f"skipped: no shared conformance runner at {runner} (MARIE_SKIP_SHARED=1)")
        print("0 passed, 0 failed")
        sys.exit(0)
    print(f"FAIL no shared conformance runner at {runner}; put shared/ beside the checkout, "
          "or set MARIE_SKIP_SHARED=1 to skip this suite on purpose")
    print("0 passed, 1 failed")
    sys.exit(1)
sys.exit(subprocess.call([sys.executable, runner, os.path.abspath(sys.argv[1])]))
