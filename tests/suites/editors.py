#!/usr/bin/env python3
"""Tests of the editor support in editors/: the TextMate grammar and the VS Code
client, Vim (and Neovim when it is installed) and Emacs.

usage: editors.py [--update] MARIE

- TextMate grammar: the vscode-tmgrammar-test assertion files
  editors/vscode/test/*.test.{plan,macro,world}, and vscode-tmgrammar-snap
  snapshots of every file under examples/ and stdlib_macros/, kept in
  editors/vscode/test/snapshots/. `--update` rewrites the snapshots (and drops
  those of files that are gone) instead of comparing them.
- VS Code: the manifest checks and the client checks (Node, no VS Code needed).
- Vim / Neovim: editors/vim/test/run.vim, headless; MARIE is used for `gq`.
- Emacs: the ERT tests of editors/emacs/test/marie-mode-test.el.

Needs node and npm (it runs `npm ci` in editors/vscode when node_modules is
missing or older than package-lock.json), vim and emacs:
`apt-get install nodejs npm vim emacs-nox`. A missing tool is a failure with a
message saying so; only Neovim is optional.
"""
import os
import re
import shutil
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EDITORS = os.path.join(ROOT, "editors")
VSCODE = os.path.join(EDITORS, "vscode")
SNAPSHOTS = os.path.join(VSCODE, "test", "snapshots")
SNAPSHOT_SOURCES = ("examples", "stdlib_macros")
MARIE_EXTENSIONS = (".plan", ".macro", ".world")
TIMEOUT = 300


class Results:
    def __init__(self):
        self.passed = 0
        self.failed = 0

    def report(self, ok, name, detail=""):
        if ok:
            self.passed += 1
            print(f"PASS {name}")
        else:
            self.failed += 1
            print(f"FAIL {name}" + (f": {detail}" if detail else ""))
        sys.stdout.flush()

    def report_lines(self, prefix, lines):
        """Reports `PASS: name` / `FAIL: name -- why` lines; returns how many there were."""
        count = 0
        for line in lines:
            match = re.match(r"(PASS|FAIL): (.*?)(?: -- (.*))?$", line)
            if match:
                count += 1
                self.report(match.group(1) == "PASS", f"{prefix}: {match.group(2)}",
                            match.group(3) or "")
        return count


def run(command, cwd=ROOT, env=None, timeout=TIMEOUT):
    try:
        return subprocess.run(command, cwd=cwd, env=env, stdin=subprocess.DEVNULL,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                              timeout=timeout)
    except subprocess.TimeoutExpired as error:
        output = error.output or ""
        if isinstance(output, bytes):
            output = output.decode("utf-8", "replace")
        return subprocess.CompletedProcess(command, 124, output + f"\n(timed out after {timeout} s)")


def tail(text, lines=12):
    kept = [line for line in text.strip().splitlines() if line.strip()][-lines:]
    return " | ".join(kept)


def plain(text):
    """Text without ANSI colour codes."""
    return re.sub(r"\x1b\[[0-9;]*m", "", text)


# --- Node, npm and the TextMate grammar

def ensure_node_modules(results):
    for tool in ("node", "npm"):
        if shutil.which(tool) is None:
            results.report(False, f"{tool} is installed",
                           f"`{tool}` is not on the PATH: apt-get install nodejs npm")
            return False
    # npm records what it installed in node_modules/.package-lock.json: install
    # again when it is missing or older than the committed lock file.
    installed = os.path.join(VSCODE, "node_modules", ".package-lock.json")
    wanted = os.path.join(VSCODE, "package-lock.json")
    if os.path.exists(installed) and os.path.getmtime(installed) >= os.path.getmtime(wanted):
        return True
    done = run(["npm", "ci", "--no-audit", "--no-fund"], cwd=VSCODE)
    results.report(done.returncode == 0, "npm ci in editors/vscode", tail(done.stdout))
    return done.returncode == 0


def tool_script(name):
    return os.path.join(VSCODE, "node_modules", "vscode-tmgrammar-test", "dist", name)


def check_grammar_assertions(results):
    test_dir = os.path.join(VSCODE, "test")
    files = sorted(f for f in os.listdir(test_dir)
                   if ".test." in f and f.endswith(MARIE_EXTENSIONS))
    if not files:
        results.report(False, "grammar assertion files", f"none found in {test_dir}")
    for name in files:
        done = run(["node", tool_script("unit.js"), "--config", "package.json",
                    os.path.join("test", name)], cwd=VSCODE)
        results.report(done.returncode == 0, f"grammar assertions {name}",
                       tail(plain(done.stdout), 20))


def check_node_tests(results):
    for script in ("manifest.test.js", "client.test.js"):
        done = run(["node", os.path.join("test", script)], cwd=VSCODE)
        lines = done.stdout.splitlines()
        count = results.report_lines(f"vscode {script[:-len('.test.js')]}", lines)
        failures = sum(line.startswith("FAIL:") for line in lines)
        if count == 0 or (done.returncode != 0 and failures == 0):
            results.report(False, f"vscode {script}", f"exit {done.returncode}: " + tail(done.stdout))


def snapshot_sources():
    """Every .plan/.macro/.world file under the snapshot folders, relative to the root."""
    found = []
    for top in SNAPSHOT_SOURCES:
        for folder, _, files in os.walk(os.path.join(ROOT, top)):
            for name in files:
                if name.endswith(MARIE_EXTENSIONS):
                    found.append(os.path.relpath(os.path.join(folder, name), ROOT))
    return sorted(found)


def committed_snapshots():
    found = []
    for folder, _, files in os.walk(SNAPSHOTS):
        for name in files:
            if name.endswith(".snap"):
                found.append(os.path.relpath(os.path.join(folder, name), SNAPSHOTS)[:-len(".snap")])
    return sorted(found)


def check_snapshots(results, update):
    sources = snapshot_sources()
    if not sources:
        print(f"note: no .plan, .macro or .world files under {', '.join(SNAPSHOT_SOURCES)}: "
              "no snapshots to compare")
    for stale in sorted(set(committed_snapshots()) - set(sources)):
        if update:
            os.remove(os.path.join(SNAPSHOTS, stale + ".snap"))
            print(f"removed the snapshot of {stale}: the file is gone")
        else:
            results.report(False, f"grammar snapshot {stale}",
                           "the file is gone but its snapshot is not: run editors.py --update")
    with tempfile.TemporaryDirectory(prefix="marie-snap-") as work:
        for source in sources:
            copy = os.path.join(work, source)
            snapshot = os.path.join(SNAPSHOTS, source + ".snap")
            os.makedirs(os.path.dirname(copy), exist_ok=True)
            shutil.copyfile(os.path.join(ROOT, source), copy)
            if not update:
                if not os.path.exists(snapshot):
                    results.report(False, f"grammar snapshot {source}",
                                   "no snapshot yet: run editors.py --update and commit it")
                    continue
                shutil.copyfile(snapshot, copy + ".snap")
            command = ["node", tool_script("snapshot.js"), "--config", "package.json", copy]
            if update:
                command.insert(2, "--updateSnapshot")
            done = run(command, cwd=VSCODE)
            ok = done.returncode == 0 and os.path.exists(copy + ".snap")
            if ok and update:
                os.makedirs(os.path.dirname(snapshot), exist_ok=True)
                shutil.copyfile(copy + ".snap", snapshot)
            detail = tail(plain(done.stdout), 30).replace(work + os.sep, "")
            if not ok and not update:
                detail += " (if the change is intended: run editors.py --update)"
            results.report(ok, f"grammar snapshot {source}" + (" (updated)" if update else ""),
                           detail)


# --- Vim and Neovim

def check_vim(results, program, marie, required):
    label = "neovim" if program == "nvim" else "vim"
    if shutil.which(program) is None:
        if required:
            results.report(False, f"{label} is installed",
                           f"`{program}` is not on the PATH: apt-get install vim")
        else:
            print(f"note: `{program}` is not installed; the Neovim checks are optional "
                  "(apt-get install neovim)")
        return
    with tempfile.TemporaryDirectory(prefix=f"marie-{label}-") as work:
        out = os.path.join(work, "results.txt")
        env = dict(os.environ, MARIE_VIM_RESULTS=out, MARIE_BINARY=marie, HOME=work,
                   XDG_CONFIG_HOME=work, XDG_DATA_HOME=work, XDG_STATE_HOME=work)
        setup = ["-c", "set rtp^=" + os.path.join(EDITORS, "vim").replace(" ", "\\ "),
                 "-c", "filetype plugin indent on", "-c", "syntax on",
                 "-S", os.path.join(EDITORS, "vim", "test", "run.vim")]
        if program == "nvim":
            command = ["nvim", "--headless", "-u", "NONE", "-i", "NONE", "-es"] + setup
        else:
            command = ["vim", "-N", "-u", "NONE", "-i", "NONE", "-es"] + setup
        done = run(command, cwd=work, env=env, timeout=120)
        lines = []
        if os.path.exists(out):
            with open(out, encoding="utf-8") as f:
                lines = f.read().splitlines()
        if results.report_lines(label, lines) == 0:
            results.report(False, f"{label} checks", f"no results (exit {done.returncode}): "
                           + tail(done.stdout))


# --- Emacs

def check_emacs(results, marie):
    if shutil.which("emacs") is None:
        results.report(False, "emacs is installed",
                       "`emacs` is not on the PATH: apt-get install emacs-nox")
        return
    with tempfile.TemporaryDirectory(prefix="marie-emacs-") as work:
        env = dict(os.environ, HOME=work, MARIE_BINARY=marie)
        # Byte-compile a copy, so that no .elc is left next to the source.
        copy = os.path.join(work, "marie-mode.el")
        shutil.copyfile(os.path.join(EDITORS, "emacs", "marie-mode.el"), copy)
        compiled = run(["emacs", "--batch", "-Q", "--eval", "(setq byte-compile-error-on-warn t)",
                        "-f", "batch-byte-compile", copy], env=env, timeout=120)
        results.report(compiled.returncode == 0, "emacs: marie-mode.el byte-compiles without warnings",
                       tail(compiled.stdout))
        done = run(["emacs", "--batch", "-Q", "-L", os.path.join(EDITORS, "emacs"),
                    "-l", os.path.join(EDITORS, "emacs", "test", "marie-mode-test.el"),
                    "-f", "ert-run-tests-batch-and-exit"], env=env, timeout=180)
    output = done.stdout
    count = failures = 0
    # A skipped test counts as failed: every test here can run where the suite runs.
    for match in re.finditer(r"^\s*(passed|FAILED|skipped)\s+\d+/\d+\s+(\S+)", output, re.M):
        count += 1
        name = match.group(2)
        detail = ""
        if match.group(1) == "skipped":
            detail = "skipped"
        elif match.group(1) == "FAILED":
            condition = re.search(r"Test " + re.escape(name) + r" condition:\n(.*?)(?:\n\s*FAILED|\Z)",
                                  output, re.S)
            detail = " ".join(condition.group(1).split())[:600] if condition else ""
        failures += match.group(1) != "passed"
        results.report(match.group(1) == "passed", f"emacs: {name}", detail)
    if count == 0 or (done.returncode != 0 and failures == 0):
        results.report(False, "emacs ERT run", f"exit {done.returncode}: " + tail(output))


def main(argv):
    args = [a for a in argv if a != "--update"]
    update = "--update" in argv
    if len(args) != 1 or args[0].startswith("-"):
        print(__doc__.strip(), file=sys.stderr)
        return 2
    marie = os.path.abspath(args[0])
    results = Results()
    if not (os.path.isfile(marie) and os.access(marie, os.X_OK)):
        results.report(False, "the marie binary", f"{marie} is not an executable file")
    if ensure_node_modules(results):
        check_grammar_assertions(results)
        check_node_tests(results)
        check_snapshots(results, update)
    check_vim(results, "vim", marie, required=True)
    check_vim(results, "nvim", marie, required=False)
    check_emacs(results, marie)
    print(f"{results.passed} passed, {results.failed} failed")
    return 1 if results.failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
