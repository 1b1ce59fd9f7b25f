#!/usr/bin/env python3
"""Load on `marie planner serve` (docs/runtime.md, "The planner service"):
VALID clients connect and send one request each, all at once, while SLOW
clients send their request one byte a second and MUTE clients send many
requests and never read the answers. Reports each valid client's answer
latency (from its connect to its answer: max, p99, median) and the
service's peak resident memory (VmHWM of /proc/PID/status).

Not run by ctest. Usage:
  benchmarks/planner_service_load.py path/to/marie [--valid 500] [--slow 20] [--mute 20]
The target on a 2-core machine: every valid client answered within 1 s, and
the service under 64 MB."""
import argparse
import os
import re
import resource
import select
import selectors
import signal
import socket
import subprocess
import sys
import threading
import time

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
plan = os.path.join(root, "examples", "quickstart", "delivery.plan")
REQUEST = (b'{"version":1,"status":["localized"],"goals":["route_planned"],'
           b'"during":[],"excluded":[]}\n')


def peak_rss_kb(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1])
    return 0


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("marie")
    parser.add_argument("--valid", type=int, default=500)
    parser.add_argument("--slow", type=int, default=20)
    parser.add_argument("--mute", type=int, default=20)
    parser.add_argument("--rounds", type=int, default=3, help="times the valid clients come")
    args = parser.parse_args()
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    resource.setrlimit(resource.RLIMIT_NOFILE, (min(hard, max(soft, 4096)), hard))

    server = subprocess.Popen([args.marie, "planner", "serve", plan, "--port", "0",
                               "--client-timeout", "30"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    ready, _, _ = select.select([server.stdout], [], [], 30)
    found = re.search(r":(\d+) ", server.stdout.readline() if ready else "")
    if not found:
        server.kill()
        sys.exit("planner serve did not start")
    port = int(found.group(1))
    print(f"service pid {server.pid} on port {port}, after start: VmHWM "
          f"{peak_rss_kb(server.pid) / 1024:.1f} MB")

    stop = threading.Event()
    slow = [socket.create_connection(("127.0.0.1", port)) for _ in range(args.slow)]

    def drip():
        for byte in REQUEST:
            for s in slow:
                try:
                    s.send(bytes([byte]))
                except OSError:
                    pass
            if stop.wait(1.0):
                return

    threading.Thread(target=drip, daemon=True).start()
    mute = []
    for _ in range(args.mute):
        s = socket.create_connection(("127.0.0.1", port))
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        s.setblocking(False)
        try:
            for _ in range(100000):
                s.send(REQUEST)
        except BlockingIOError:
            pass
        mute.append(s)
    time.sleep(0.5)

    latencies, unanswered = [], 0
    for _ in range(args.rounds):
        selector = selectors.DefaultSelector()
        started = {}
        for _ in range(args.valid):
            s = socket.socket()
            s.setblocking(False)
            started[s] = time.monotonic()
            s.connect_ex(("127.0.0.1", port))
            selector.register(s, selectors.EVENT_WRITE)
        buffers = {s: b"" for s in started}
        deadline = time.monotonic() + 30
        while selector.get_map() and time.monotonic() < deadline:
            for key, events in selector.select(timeout=1):
                s = key.fileobj
                if events & selectors.EVENT_WRITE:
                    s.send(REQUEST)
                    selector.modify(s, selectors.EVENT_READ)
                    continue
                try:
                    chunk = s.recv(4096)
                except OSError:
                    chunk = b""
                buffers[s] += chunk
                if b"\n" in buffers[s] or not chunk:
                    selector.unregister(s)
                    if b'"macro":"replan_route"' in buffers[s]:
                        latencies.append(time.monotonic() - started[s])
                    else:
                        unanswered += 1
        unanswered += len(selector.get_map())
        for s in started:
            s.close()
        time.sleep(0.2)

    held = sum(1 for s in slow + mute if s.fileno() >= 0)
    rss = peak_rss_kb(server.pid)
    stop.set()
    server.send_signal(signal.SIGTERM)
    server.wait(timeout=10)
    for s in slow + mute:
        s.close()

    latencies.sort()
    n = len(latencies)
    if n == 0:
        sys.exit("no valid client was answered")
    p99 = latencies[min(n - 1, int(n * 0.99))]
    print(f"{args.rounds} rounds of {args.valid} simultaneous valid clients, with {args.slow} slow "
          f"and {args.mute} non-reading clients held ({held} open at the end)")
    print(f"answered {n}, unanswered {unanswered}")
    print(f"latency: max {latencies[-1] * 1000:.1f} ms, p99 {p99 * 1000:.1f} ms, "
          f"median {latencies[n // 2] * 1000:.1f} ms")
    print(f"service peak RSS (VmHWM): {rss / 1024:.1f} MB")
    within = unanswered == 0 and latencies[-1] < 1.0 and rss < 64 * 1024
    print("target met: every valid client within 1 s, under 64 MB" if within
          else "target NOT met")
    sys.exit(0 if within else 1)


if __name__ == "__main__":
    main()
