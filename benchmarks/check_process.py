#!/usr/bin/env python3
"""Whole-process cost of `marie check` on a large generated plan: median wall
time and peak resident memory over several runs (docs/performance.md).

usage: check_process.py MARIE [--nodes N ...] [--runs R] [--keep DIR]

The plan is the shape of the BehaviorTree.CPP load comparison: composites of
up to ten successors, `and` and `or` alternating by depth, leaves alternating
two operations, each leaf with an `initial` and a `turn_on` over two pools of
32 flags, so that the checker has real work and the program is clean (no
diagnostic to render). Peak memory is the child's maximum resident set size
as the kernel reports it (getrusage), time is wall-clock from spawn to exit,
and CPU time (user and system, median) is given beside it for a loaded machine.

The kernel counts in a child's peak the memory of the process that spawned
it, which the child shares until its exec: so the plans are written by a
child of this script, which itself stays a few megabytes.
"""
import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time


def generate(nodes, fanout=10):
    """The plan of `nodes` nodes, mission root included, as text."""
    flags = [f"a{i}" for i in range(32)] + [f"b{i}" for i in range(32)]
    out = ["flags { " + ", ".join(flags) + " }", "operation act(k: int);",
           "operation probe(k: int);", ""]
    count = [1]  # the mission root

    # Depth first with an explicit stack: a million nodes nest only six deep,
    # but the recursion of a generator is not what is measured.
    def emit(budget, depth, indent):
        kids = min(fanout, budget)
        if kids == 0:
            return
        base, extra = divmod(budget - kids, kids)
        for i in range(kids):
            sub = base + (1 if i < extra else 0)
            pad = "  " * indent
            k = count[0]
            count[0] += 1
            if sub == 0:
                op = "act" if k % 2 else "probe"
                out.append(f"{pad}simple {op}(k: {k}) {{ initial: !a{k % 32}; "
                           f"turn_on: b{k % 32}; }}")
            else:
                kind = "or" if depth % 2 else "and"
                out.append(f"{pad}{kind} n{k} {{")
                emit(sub, depth + 1, indent + 1)
                out.append(f"{pad}}}")

    out.append("mission big {")
    emit(nodes - 1, 1, 1)
    out.append("}")
    return "\n".join(out) + "\n"


def write_plan(nodes, path):
    """Writes the plan of `nodes` nodes from a child process (see above);
    returns its size in bytes."""
    subprocess.run([sys.executable, os.path.abspath(__file__), "--write-plan", str(nodes), path],
                   check=True)
    return os.path.getsize(path)


def run_once(marie, plan):
    """Wall seconds, CPU seconds and peak RSS in MB of one `marie check PLAN`."""
    start = time.perf_counter()
    child = subprocess.Popen([marie, "check", plan], stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE)
    _, status, usage = os.wait4(child.pid, 0)
    elapsed = time.perf_counter() - start
    stderr = child.stderr.read().decode(errors="replace")
    child.stderr.close()
    code = os.waitstatus_to_exitcode(status)
    if code != 0 or stderr:
        sys.exit(f"marie check failed on the generated plan (exit {code}):\n{stderr[:2000]}")
    cpu = usage.ru_utime + usage.ru_stime
    return elapsed, cpu, usage.ru_maxrss / 1024.0  # ru_maxrss is in KB on Linux


def main():
    if len(sys.argv) == 4 and sys.argv[1] == "--write-plan":
        with open(sys.argv[3], "w") as f:
            f.write(generate(int(sys.argv[2])))
        return
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("marie", help="the marie program (a Release build)")
    parser.add_argument("--nodes", type=int, nargs="+", default=[100_000, 1_000_000])
    parser.add_argument("--runs", type=int, default=7, help="runs per size (default 7)")
    parser.add_argument("--keep", help="write the plans into DIR and keep them")
    args = parser.parse_args()
    marie = os.path.abspath(args.marie)

    folder = args.keep or tempfile.mkdtemp(prefix="marie-check-process-")
    os.makedirs(folder, exist_ok=True)
    print(f"{'nodes':>9}  {'MB':>6}  {'median s':>9}  {'min s':>7}  {'max s':>7}  "
          f"{'CPU s':>7}  {'peak RSS MB':>11}  {'B/node':>7}")
    try:
        for nodes in args.nodes:
            plan = os.path.join(folder, f"tree_{nodes}.plan")
            size = write_plan(nodes, plan)
            run_once(marie, plan)  # warm the page cache and the binary
            times, cpus, peaks = [], [], []
            for _ in range(args.runs):
                elapsed, cpu, peak = run_once(marie, plan)
                times.append(elapsed)
                cpus.append(cpu)
                peaks.append(peak)
            peak = statistics.median(peaks)
            own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
            if own >= 0.8 * peak:
                print(f"warning: this script's own peak ({own:.1f} MB) is close to the figure, "
                      "which it may hide", file=sys.stderr)
            print(f"{nodes:>9}  {size / 1e6:>6.1f}  {statistics.median(times):>9.3f}  "
                  f"{min(times):>7.3f}  {max(times):>7.3f}  {statistics.median(cpus):>7.3f}  "
                  f"{peak:>11.1f}  "
                  f"{peak * 1024 * 1024 / nodes:>7.0f}", flush=True)
            if not args.keep:
                os.remove(plan)
    finally:
        if not args.keep:
            try:
                os.rmdir(folder)
            except OSError:
                pass


if __name__ == "__main__":
    main()
