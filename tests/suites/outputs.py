#!/usr/bin/env python3
"""Outputs that fail: every write of `marie` is checked, and files written
whole appear atomically (docs/tools.md, "Outputs").

  - a trace, the live view, standard output of fmt, compile, graph, check
    --format json and experiment on /dev/full: exit 4 and a message naming
    what could not be written;
  - a write that fails midway in a regular file (RLIMIT_FSIZE with SIGXFSZ
    ignored gives EFBIG): exit 4, the old file intact, no temporary left;
  - `experiment --output` killed by SIGINT or SIGTERM midway: the shard file
    of an earlier run is intact;
  - `fmt -i` through a symbolic link, on a hard link, on a read-only file, a
    file of mode 0640 and (as root) a file of another owner and a file the
    user may not write.

Usage: python3 tests/suites/outputs.py PATH/TO/marie   (from the repo root)
"""
import json
import os
import resource
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
QUICKSTART = os.path.join(ROOT, "examples", "quickstart", "delivery.plan")
QUICKSTART_WORLD = os.path.join(ROOT, "examples", "quickstart", "delivery.world")
HALLWAY = os.path.join(ROOT, "examples", "hallway", "hallway.plan")
NOBODY = 65534

# Formatting spreads this over several lines: the formatted text is longer.
UNFORMATTED = "flags{a,b}\nmission m{initial:a;final:b;simple go(){turn_on:b;}}\noperation go();\n"


def check(condition, message):
    if not condition:
        raise AssertionError(message)


def run(marie, *args, stdout=None, limit=None, user=None, cwd=None, timeout=120):
    """Runs marie; `limit` caps the size of any file it writes (RLIMIT_FSIZE),
    with SIGXFSZ ignored so that the write fails with EFBIG instead."""
    def preexec():
        if limit is not None:
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    kwargs = {"user": user} if user is not None else {}
    out = stdout if stdout is not None else subprocess.PIPE
    return subprocess.run([marie, *args], stdout=out, stderr=subprocess.PIPE, text=True,
                          timeout=timeout, preexec_fn=preexec, cwd=cwd, **kwargs)


def to_dev_full(marie, *args, **kwargs):
    with open("/dev/full", "w") as full:
        return run(marie, *args, stdout=full, **kwargs)


def expect_output_error(result, *needles):
    check(result.returncode == 4, f"exit {result.returncode}, expected 4: {result.stderr.strip()!r}")
    for needle in needles:
        check(needle in result.stderr, f"no {needle!r} in {result.stderr.strip()!r}")
    check("exception" not in result.stderr, f"library text: {result.stderr.strip()!r}")


def leftovers(folder):
    return [name for name in os.listdir(folder) if name.endswith(".tmp")]


def case_trace_on_dev_full(marie):
    result = run(marie, "run", QUICKSTART, "--world", QUICKSTART_WORLD, "-q", "--trace", "/dev/full")
    expect_output_error(result, "cannot write the trace to `/dev/full`", "No space left on device")
    result = to_dev_full(marie, "run", QUICKSTART, "--world", QUICKSTART_WORLD, "--trace", "-")
    expect_output_error(result, "cannot write the trace to standard output")
    return "--trace /dev/full and --trace - > /dev/full exit 4"


def case_live_view_on_dev_full(marie):
    result = to_dev_full(marie, "run", QUICKSTART, "--world", QUICKSTART_WORLD)
    expect_output_error(result, "cannot write the live view", "No space left on device")
    return "the live view to /dev/full exits 4"


def case_trace_cut_by_file_size_limit(marie):
    with tempfile.TemporaryDirectory() as folder:
        trace = os.path.join(folder, "trace.jsonl")
        whole = run(marie, "run", HALLWAY, "--world", "hallway", "--seed", "1", "-q", "--trace", trace)
        check(whole.returncode in (0, 1), f"unlimited run: exit {whole.returncode}")
        size = os.path.getsize(trace)
        limit = 4096
        check(size > 2 * limit, f"the trace has {size} bytes only")
        whole = run(marie, "run", HALLWAY, "--world", "hallway", "--seed", "1")
        cut = run(marie, "run", HALLWAY, "--world", "hallway", "--seed", "1", "--trace", trace,
                  limit=limit)
        expect_output_error(cut, "cannot write the trace", "File too large")
        check(os.path.getsize(trace) <= limit, "the trace went past the limit")
        # The run stops rather than going on blind, and ends its mission.
        lines, all_lines = cut.stdout.splitlines(), whole.stdout.splitlines()
        check(lines and "mission failed" in lines[-1],
              f"the live view does not end the mission: {lines[-1:]}")
        check("(output_error)" in lines[-1],
              f"the mission's reason is not the failed output: {lines[-1:]}")
        check(len(lines) < len(all_lines) // 2,
              f"the run went on: {len(lines)} of {len(all_lines)} lines of the live view")
    return (f"a trace of {size} bytes cut at {limit}: exit 4, the run stopped after "
            f"{len(lines)} of {len(all_lines)} live-view lines")


def case_standard_output_on_dev_full(marie):
    with tempfile.TemporaryDirectory() as folder:
        plan = os.path.join(folder, "f.plan")
        with open(plan, "w") as f:
            f.write(UNFORMATTED)
        cases = [
            (("fmt", plan), "marie fmt: cannot write standard output"),
            (("compile", QUICKSTART, "--emit", "ir"), "marie compile: cannot write standard output"),
            (("graph", QUICKSTART), "marie graph: cannot write standard output"),
            (("check", QUICKSTART, "--format", "json"), "marie check: cannot write standard output"),
            (("experiment", QUICKSTART, "--world", QUICKSTART_WORLD, "--trials", "2"),
             "cannot write the summary to standard output"),
        ]
        for args, needle in cases:
            expect_output_error(to_dev_full(marie, *args), needle, "No space left on device")
    return f"{len(cases)} subcommands exit 4 on a full standard output"


def case_files_on_dev_full(marie):
    with tempfile.TemporaryDirectory() as folder:
        full_dot = os.path.join(folder, "full.dot")
        os.symlink("/dev/full", full_dot)
        expect_output_error(run(marie, "graph", QUICKSTART, "-o", full_dot), "cannot write", "full.dot")
        expect_output_error(run(marie, "compile", QUICKSTART, "--emit", "ir", "-o", "/dev/full"),
                            "cannot write `/dev/full`")
        check(os.path.islink(full_dot), "the link to /dev/full was replaced")
        expect_output_error(run(marie, "run", HALLWAY, "--world", "hallway", "-q", "--svg", "/dev/full"),
                            "cannot write `/dev/full`", "No space left on device")
    return "graph -o, compile -o and run --svg on /dev/full exit 4"


def case_whole_files_survive_a_failed_write(marie):
    with tempfile.TemporaryDirectory() as folder:
        plan = os.path.join(folder, "f.plan")
        with open(plan, "w") as f:
            f.write(UNFORMATTED)
        result = run(marie, "fmt", "-i", plan, limit=len(UNFORMATTED) - 10)
        expect_output_error(result, "marie fmt: cannot write", "File too large")
        check("cannot read" not in result.stderr, f"a write error told as a read error: {result.stderr!r}")
        check(open(plan).read() == UNFORMATTED, "the original changed")
        check(leftovers(folder) == [], f"temporaries left: {leftovers(folder)}")

        dot = os.path.join(folder, "tree.dot")
        for out in (dot,):
            with open(out, "w") as f:
                f.write("old\n")
            result = run(marie, "graph", QUICKSTART, "-o", out, limit=100)
            expect_output_error(result, "cannot write", "File too large")
            check(open(out).read() == "old\n", f"{out} changed")
        ir = os.path.join(folder, "ir.json")
        with open(ir, "w") as f:
            f.write("old\n")
        expect_output_error(run(marie, "compile", QUICKSTART, "--emit", "ir", "-o", ir, limit=100),
                            "cannot write", "File too large")
        check(open(ir).read() == "old\n", "compile -o changed the old file")

        shard = os.path.join(folder, "shard.json")
        args = ("experiment", QUICKSTART, "--world", QUICKSTART_WORLD, "--trials", "3",
                "--shard", "1/1", "--output", shard)
        first = run(marie, *args)
        check(first.returncode == 0, f"experiment exit {first.returncode}: {first.stderr.strip()}")
        good = open(shard).read()
        result = run(marie, *args, "--seed", "5", limit=len(good) // 2)
        expect_output_error(result, f"cannot write `{shard}`", "File too large")
        check(open(shard).read() == good, "the shard file of the earlier run changed")

        report = os.path.join(folder, "report")
        first = run(marie, "experiment", QUICKSTART, "--world", QUICKSTART_WORLD, "--trials", "2",
                    "--report", report)
        check(first.returncode == 0, f"report run exit {first.returncode}")
        html = open(os.path.join(report, "index.html")).read()
        result = run(marie, "experiment", QUICKSTART, "--world", QUICKSTART_WORLD, "--trials", "2",
                     "--seed", "9", "--report", report, limit=len(html) // 2)
        expect_output_error(result, "cannot write the report", "File too large")
        check(open(os.path.join(report, "index.html")).read() == html, "the report changed")
        check(leftovers(folder) == [] and leftovers(report) == [], "temporaries left")
    return "fmt -i, graph -o, compile -o, --output and --report keep the old file on EFBIG"


def case_outputs_refused_up_front(marie):
    with tempfile.TemporaryDirectory() as folder:
        plain = os.path.join(folder, "plain")
        with open(plain, "w") as f:
            f.write("not a folder\n")
        base = ("experiment", QUICKSTART, "--world", QUICKSTART_WORLD, "--trials", "2")
        for args, needle in ((("--report", plain), "is not a directory"),
                             (("--report", os.path.join(plain, "sub")), "is not a directory"),
                             (("--output", os.path.join(folder, "no", "shard.json")),
                              "No such file or directory")):
            result = run(marie, *base, *args)
            check(result.returncode == 2, f"{args}: exit {result.returncode}: {result.stderr.strip()!r}")
            check(needle in result.stderr, f"{args}: no {needle!r} in {result.stderr.strip()!r}")
            check(result.stdout == "", f"{args}: the trials ran before the refusal")
        merge = run(marie, "experiment", "merge", plain, "--report", plain)
        check(merge.returncode == 2 and "report" in merge.stderr, f"merge --report: {merge.stderr!r}")
    return "--report on a file and --output in a missing folder refused before the trials"


def case_output_survives_signals(marie):
    with tempfile.TemporaryDirectory() as folder:
        shard = os.path.join(folder, "shard.json")
        args = ["experiment", HALLWAY, "--world", "hallway", "--shard", "1/1", "--output", shard]
        first = run(marie, *args, "--trials", "2")
        check(first.returncode == 0, f"experiment exit {first.returncode}: {first.stderr.strip()}")
        good = open(shard).read()
        kept = []
        for signal_number in (signal.SIGINT, signal.SIGTERM):
            proc = subprocess.Popen([marie, *args, "--trials", "100000", "--jobs", "1"],
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            time.sleep(1.0)
            check(proc.poll() is None, "the long experiment ended by itself")
            proc.send_signal(signal_number)
            try:
                proc.wait(timeout=60)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
                raise AssertionError(f"{signal_number.name} did not end the experiment")
            check(open(shard).read() == good, f"{signal_number.name} changed the shard file")
            check(leftovers(folder) == [], f"temporaries left: {leftovers(folder)}")
            kept.append(f"{signal_number.name} exit {proc.returncode}")
    return "the earlier shard file survives " + ", ".join(kept)


def case_fmt_in_place_keeps_the_file(marie):
    with tempfile.TemporaryDirectory() as folder:
        real = os.path.join(folder, "real")
        os.mkdir(real)
        target = os.path.join(real, "f.plan")
        link = os.path.join(folder, "link.plan")
        with open(target, "w") as f:
            f.write(UNFORMATTED)
        os.symlink(os.path.join("real", "f.plan"), link)
        result = run(marie, "fmt", "-i", link)
        check(result.returncode == 0, f"symlink: exit {result.returncode}: {result.stderr.strip()}")
        check(os.path.islink(link), "the symbolic link became a regular file")
        formatted = open(target).read()
        check(formatted != UNFORMATTED, "the file the link points to was not formatted")

        first, second = os.path.join(folder, "a.plan"), os.path.join(folder, "b.plan")
        with open(first, "w") as f:
            f.write(UNFORMATTED)
        os.link(first, second)
        result = run(marie, "fmt", "-i", first)
        check(result.returncode == 0, f"hard link: exit {result.returncode}: {result.stderr.strip()}")
        check(os.stat(first).st_ino == os.stat(second).st_ino, "the hard link was broken")
        check(open(second).read() == formatted, "the other name does not see the formatted text")

        private = os.path.join(folder, "private.plan")
        with open(private, "w") as f:
            f.write(UNFORMATTED)
        os.chmod(private, 0o640)
        result = run(marie, "fmt", "-i", private)
        check(result.returncode == 0, f"0640: exit {result.returncode}")
        check(stat.S_IMODE(os.stat(private).st_mode) == 0o640,
              f"mode became {oct(stat.S_IMODE(os.stat(private).st_mode))}")

        read_only = os.path.join(folder, "read_only.plan")
        with open(read_only, "w") as f:
            f.write(UNFORMATTED)
        os.chmod(read_only, 0o444)
        result = run(marie, "fmt", "-i", read_only)
        expect_output_error(result, "cannot write", "read_only.plan")
        check(open(read_only).read() == UNFORMATTED, "the read-only file was rewritten")
        check(stat.S_IMODE(os.stat(read_only).st_mode) == 0o444, "the read-only file's mode changed")
        check(leftovers(folder) == [] and leftovers(real) == [], "temporaries left")
        notes = ["symlink, hard link, 0640, 0444"]

        if os.geteuid() == 0:
            owned = os.path.join(folder, "owned.plan")
            with open(owned, "w") as f:
                f.write(UNFORMATTED)
            os.chown(owned, NOBODY, NOBODY)
            result = run(marie, "fmt", "-i", owned)
            check(result.returncode == 0, f"owner: exit {result.returncode}")
            info = os.stat(owned)
            check((info.st_uid, info.st_gid) == (NOBODY, NOBODY),
                  f"owner became {info.st_uid}:{info.st_gid}")

            # A user who may create files in the folder but not write the file.
            shared = os.path.join(folder, "shared")
            os.mkdir(shared)
            os.chmod(folder, 0o755)
            os.chmod(shared, 0o777)
            theirs = os.path.join(shared, "theirs.plan")
            with open(theirs, "w") as f:
                f.write(UNFORMATTED)
            os.chmod(theirs, 0o644)
            result = run(marie, "fmt", "-i", theirs, user=NOBODY, cwd="/")
            expect_output_error(result, "cannot write", "Permission denied")
            check(open(theirs).read() == UNFORMATTED, "a file the user may not write was rewritten")
            check(os.stat(theirs).st_uid == 0, "the file changed hands")
            # A file the user may write in a folder they may not: rewritten in place.
            locked = os.path.join(folder, "locked")
            os.mkdir(locked)
            os.chmod(locked, 0o755)
            open_file = os.path.join(locked, "open.plan")
            with open(open_file, "w") as f:
                f.write(UNFORMATTED)
            os.chmod(open_file, 0o666)
            result = run(marie, "fmt", "-i", open_file, user=NOBODY, cwd="/")
            check(result.returncode == 0, f"locked folder: exit {result.returncode}: {result.stderr.strip()}")
            check(open(open_file).read() == formatted, "the file in a locked folder was not formatted")
            check(os.stat(open_file).st_uid == 0, "the file in a locked folder changed hands")
            notes.append("another owner, another user's file, a locked folder")
    return ", ".join(notes)


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    marie = os.path.abspath(sys.argv[1])
    passed = failed = 0
    for case in (case_trace_on_dev_full, case_live_view_on_dev_full,
                 case_trace_cut_by_file_size_limit, case_standard_output_on_dev_full,
                 case_files_on_dev_full, case_whole_files_survive_a_failed_write,
                 case_outputs_refused_up_front, case_output_survives_signals, case_fmt_in_place_keeps_the_file):
        try:
            note = case(marie)
            print(f"PASS {case.__name__}: {note}")
            passed += 1
        except (AssertionError, subprocess.TimeoutExpired, OSError, ValueError) as e:
            print(f"FAIL {case.__name__}: {e}")
            failed += 1
    print(f"{passed} passed, {failed} failed")
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
