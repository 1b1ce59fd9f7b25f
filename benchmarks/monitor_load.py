#!/usr/bin/env python3
"""Load on the live monitor (docs/monitor.md): what watching costs a run.

  - A 100,000-node plan: the size of /api/structure and the time to serve
    it, and the time headless Chromium takes to show the page (when
    Chromium is installed).
  - A run of N events (a plan of `and` nodes whose leaves take one tick
    each), alone, watched by one page that reads (a plain SSE reader), and
    watched by one that never reads: the run's wall time and peak resident
    memory (VmHWM of /proc/PID/status) in each case.

Not run by ctest. Usage:
  benchmarks/monitor_load.py path/to/marie [--nodes 100000] [--events 10000]
Uses the tree generator and the browser driver of tests/suites/monitor.py."""
import argparse
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(root, "tests", "suites"))
import monitor as suite  # noqa: E402  the generator and the browser driver


def peak_while_running(process):
    peak = 0
    while process.poll() is None:
        peak = max(peak, suite.peak_memory_kib(process.pid))
        time.sleep(0.02)
    return peak


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("marie")
    parser.add_argument("--nodes", type=int, default=100_000)
    parser.add_argument("--events", type=int, default=10_000)
    args = parser.parse_args()
    marie = os.path.abspath(args.marie)
    with tempfile.TemporaryDirectory() as folder:
        suite.FOLDER = folder
        try:
            world = os.path.join(folder, "tick.world")
            with open(world, "w") as f:
                f.write("world tick {\n  act -> ok after 100 ms;\n}\n")

            big = os.path.join(folder, "big.plan")
            suite.generate_plan(big, args.nodes, kinds=("and", "and"))
            run = suite.Marie([marie, "run", big, "--world", world, "--quiet", "--monitor", "0",
                               "--monitor-control", "--monitor-paused"], "monitor at")
            began = time.time()
            size = len(urllib.request.urlopen(run.url + "api/structure", timeout=60).read())
            print(f"{args.nodes} nodes: /api/structure {size / 1e6:.1f} MB in "
                  f"{time.time() - began:.2f} s")
            chromium = shutil.which("chromium")
            if chromium:
                browser = suite.Browser(chromium, folder)
                began = time.time()
                browser.open(run.url)
                browser.wait_for("document.body.dataset.state === 'paused'", "the page", 120)
                print(f"{args.nodes} nodes: the page is ready in {time.time() - began:.2f} s")
            print(f"{args.nodes} nodes: peak memory of marie {suite.peak_memory_kib(run.process.pid) // 1024} MiB")
            run.post("stop")
            run.wait(60)

            plan = os.path.join(folder, "events.plan")
            suite.generate_plan(plan, args.events // 2 + args.events // 20, kinds=("and", "and"))
            command = [marie, "run", plan, "--world", world, "--quiet", "--trace",
                       os.path.join(folder, "t.jsonl")]
            for case in ("alone", "a page that reads", "a page that never reads"):
                if case == "alone":
                    began = time.time()
                    process = suite.start(command)
                    peak = peak_while_running(process)
                else:
                    watched = suite.Marie(command + ["--monitor", "0", "--monitor-control",
                                                     "--monitor-paused"], "monitor at")
                    host, port = watched.url[7:-1].split(":")
                    client = socket.create_connection((host, int(port)))
                    if case == "a page that never reads":
                        client.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
                    client.sendall(f"GET /api/events HTTP/1.1\r\nHost: {host}\r\n\r\n".encode())
                    if case == "a page that reads":
                        threading.Thread(target=lambda: [None for _ in iter(
                            lambda: client.recv(65536), b"")], daemon=True).start()
                    time.sleep(0.3)
                    began = time.time()
                    watched.post("resume")
                    peak = peak_while_running(watched.process)
                    client.close()
                events = sum(1 for _ in open(os.path.join(folder, "t.jsonl")))
                print(f"{events} events, {case}: {time.time() - began:.2f} s, "
                      f"peak memory {peak // 1024} MiB")
        finally:
            suite.kill_all()


if __name__ == "__main__":
    main()
