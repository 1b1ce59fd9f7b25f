#!/usr/bin/env python3
"""Runs the language reference's shared conformance cases (../shared/conformance
beside the checkout) with their own runner. The cases are copied into
tests/cases as well, so the suite still tests them where shared/ is absent."""
import os
import subprocess
import sys

root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
runner = os.path.join(os.path.dirname(root), "shared", "conformance", "run.py")
if len(sys.argv) != 2:
    sys.exit("usage: shared_conformance.py MARIE")
if not os.path.exists(runner):
    print(f"no shared conformance runner at {runner}; the copies in tests/cases cover its cases")
    print("0 passed, 0 failed")
    sys.exit(0)
sys.exit(subprocess.call([sys.executable, runner, os.path.abspath(sys.argv[1])]))
