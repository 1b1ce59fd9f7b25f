#!/usr/bin/env python3
"""The live monitor in a real browser (docs/monitor.md).

usage: monitor.py MARIE_BINARY

Runs `marie run --monitor` and `marie monitor` on free loopback ports and
opens their page in headless Chromium, driven over the DevTools protocol
(a small websocket client below, standard library only). It checks the DOM
during scripted runs (an inserted macro under its node with the step that
chose it, a failed node with its reason, the flags table changing, the
hallway map with the robot's path and echoes), the replay of a trace with
the time slider, pause / step / stop from the page leaving a complete
trace, the server's answers to bad requests and a stalled client, and a
100,000-node plan with a run of 10,000 events. Screenshots go to
$MARIE_SCREENSHOTS (docs/ to refresh those of docs/monitor.md), else to a
temporary folder. Without Chromium it says so and skips, except under CI
(CI=true), where Chromium is installed and missing it is a failure.
Every process it starts is killed whatever happens.
"""
import base64
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.request

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DEADLINE = 30.0  # seconds for anything the page should show: generous
PROCESSES = []
FAILURES = []
FOLDER = None  # the test's temporary folder


def fail(message):
    FAILURES.append(message)
    print("FAIL:", message)


def check(condition, message):
    if not condition:
        fail(message)
    return condition


def kill_all():
    # Processes of the browser that left its group still name the test's folder.
    if FOLDER:
        for pid in os.listdir("/proc"):
            if pid.isdigit() and int(pid) != os.getpid():
                try:
                    with open(f"/proc/{pid}/cmdline", "rb") as f:
                        if FOLDER.encode() in f.read():
                            os.kill(int(pid), signal.SIGKILL)
                except OSError:
                    pass
    for p in PROCESSES:
        if p.poll() is None:
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except OSError:
                pass
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                pass


def start(args, cwd=REPO, **kw):
    p = subprocess.Popen(args, start_new_session=True, cwd=cwd, **kw)
    PROCESSES.append(p)
    return p


# ------------------------------------------------------------------ websocket + CDP

class WebSocket:
    def __init__(self, url):
        m = re.match(r"ws://([^/:]+):(\d+)(/.*)", url)
        self.sock = socket.create_connection((m.group(1), int(m.group(2))), timeout=DEADLINE)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall((f"GET {m.group(3)} HTTP/1.1\r\nHost: {m.group(1)}:{m.group(2)}\r\n"
                           "Upgrade: websocket\r\nConnection: Upgrade\r\n"
                           f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n").encode())
        head = b""
        while b"\r\n\r\n" not in head:
            chunk = self.sock.recv(1)
            if not chunk:
                raise ConnectionError("the browser closed the websocket handshake")
            head += chunk
        if b" 101 " not in head.split(b"\r\n")[0]:
            raise ConnectionError("websocket refused: " + head.decode(errors="replace"))

    def _exact(self, n):
        data = b""
        while len(data) < n:
            chunk = self.sock.recv(n - len(data))
            if not chunk:
                raise ConnectionError("the browser closed the websocket")
            data += chunk
        return data

    def send(self, text):
        payload = text.encode()
        header = bytes([0x81])
        n = len(payload)
        if n < 126:
            header += bytes([0x80 | n])
        elif n < 65536:
            header += bytes([0x80 | 126]) + n.to_bytes(2, "big")
        else:
            header += bytes([0x80 | 127]) + n.to_bytes(8, "big")
        mask = os.urandom(4)
        self.sock.sendall(header + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload)))

    def receive(self):
        message = b""
        while True:
            b0, b1 = self._exact(2)
            n = b1 & 0x7F
            if n == 126:
                n = int.from_bytes(self._exact(2), "big")
            elif n == 127:
                n = int.from_bytes(self._exact(8), "big")
            data = self._exact(n)
            opcode = b0 & 0x0F
            if opcode == 9:  # ping
                self.sock.sendall(bytes([0x8A, 0x80]) + os.urandom(4))
                continue
            if opcode == 8:
                raise ConnectionError("the browser closed the websocket")
            message += data
            if b0 & 0x80:
                return message.decode()


class Browser:
    def __init__(self, chromium, folder):
        self.profile = os.path.join(folder, "profile")
        # Its home is the test's folder, so that nothing it leaves (a crash
        # handler that leaves its process group) escapes kill_all().
        self.process = start([chromium, "--headless=new", "--no-sandbox", "--disable-gpu",
                              "--no-first-run", "--no-default-browser-check",
                              "--disable-breakpad", "--disable-crash-reporter",
                              "--remote-debugging-port=0", "--remote-allow-origins=*",
                              f"--user-data-dir={self.profile}", "--window-size=1400,900",
                              "about:blank"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             env=dict(os.environ, HOME=folder))
        port_file = os.path.join(self.profile, "DevToolsActivePort")
        until = time.time() + DEADLINE
        while not (os.path.exists(port_file) and open(port_file).read().count("\n") >= 1):
            if time.time() > until or self.process.poll() is not None:
                raise RuntimeError("chromium did not open its debugging port")
            time.sleep(0.1)
        port = int(open(port_file).read().split()[0])
        until = time.time() + DEADLINE
        while True:
            try:
                targets = json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list"))
                pages = [t for t in targets if t["type"] == "page"]
                if pages:
                    break
            except OSError:
                pass
            if time.time() > until:
                raise RuntimeError("chromium shows no page to drive")
            time.sleep(0.1)
        self.ws = WebSocket(pages[0]["webSocketDebuggerUrl"])
        self.next_id = 0
        self.call("Page.enable")
        self.call("Emulation.setDeviceMetricsOverride",
                  {"width": 1400, "height": 900, "deviceScaleFactor": 1, "mobile": False})

    def call(self, method, params=None):
        self.next_id += 1
        self.ws.send(json.dumps({"id": self.next_id, "method": method, "params": params or {}}))
        while True:
            answer = json.loads(self.ws.receive())
            if answer.get("id") == self.next_id:
                if "error" in answer:
                    raise RuntimeError(f"{method}: {answer['error']}")
                return answer["result"]

    def evaluate(self, expression):
        result = self.call("Runtime.evaluate", {"expression": expression, "returnByValue": True,
                                                "awaitPromise": True})
        if "exceptionDetails" in result:
            raise RuntimeError(f"the page threw on `{expression}`: {result['exceptionDetails']}")
        return result["result"].get("value")

    def wait_for(self, expression, what, timeout=DEADLINE):
        until = time.time() + timeout
        while time.time() < until:
            value = self.evaluate(expression)
            if value:
                return value
            time.sleep(0.1)
        fail(f"the page never showed {what} (`{expression}`)")
        return None

    def open(self, url):
        self.call("Page.navigate", {"url": url})
        self.wait_for("document.body && document.body.dataset.state !== 'loading'", "its first state")

    def screenshot(self, path):
        data = self.call("Page.captureScreenshot", {"format": "png"})["data"]
        with open(path, "wb") as f:
            f.write(base64.b64decode(data))
        print("screenshot:", path)


# ------------------------------------------------------------------ marie

class Marie:
    """One `marie` process whose stderr names the page's address."""

    def __init__(self, args, marker, cwd=REPO):
        self.process = start(args, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                             text=True)
        self.lines = []
        self.url = None
        found = threading.Event()

        def read():
            for line in self.process.stderr:
                self.lines.append(line)
                m = re.search(marker + r" (http://\S+/)", line)
                if m and not found.is_set():
                    self.url = m.group(1)
                    found.set()
            found.set()

        threading.Thread(target=read, daemon=True).start()
        # A large plan compiles first: slow under the sanitizers.
        if not found.wait(4 * DEADLINE) or self.url is None:
            raise RuntimeError("marie named no address: " + "".join(self.lines))

    def wait(self, timeout=DEADLINE):
        try:
            return self.process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            fail(f"marie did not end within {timeout} s")
            return None

    def post(self, action):
        request = urllib.request.Request(self.url + "api/control?do=" + action, data=b"", method="POST")
        try:
            return urllib.request.urlopen(request, timeout=DEADLINE).status
        except urllib.error.HTTPError as e:
            return e.code


def read_trace(path):
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


def trace_is_complete(events):
    """Ends with a `mission` event, and every node that started has ended."""
    open_nodes = set()
    for e in events:
        if e["event"] == "start":
            open_nodes.add(e["node"])
        elif e["event"] in ("success", "failure"):
            open_nodes.discard(e["node"])
    return bool(events) and events[-1]["event"] == "mission" and not open_nodes


def row(path):
    return f"document.querySelector('[data-path=\"{path}\"]')"


# ------------------------------------------------------------------ the cases

QUICKSTART = os.path.join("examples", "quickstart")  # relative: the page shows the path


def live_run(marie, browser, shots, folder):
    """A scripted run watched from its first tick: failure, repair, flags."""
    trace = os.path.join(folder, "live.jsonl")
    run = Marie([marie, "run", os.path.join(QUICKSTART, "delivery.plan"), "--world",
                 os.path.join(QUICKSTART, "delivery.world"), "--quiet", "--trace", trace,
                 "--monitor", "0", "--monitor-control", "--monitor-paused"], "monitor at")
    browser.open(run.url)
    browser.wait_for("document.body.dataset.state === 'paused'", "the paused run")
    check(browser.evaluate(row("deliver") + ".querySelector('.state').textContent") == "running",
          "the mission root is running after tick 0")
    check(browser.evaluate(row("deliver/plan_route") + ".querySelector('.kind').textContent")
          == "simple", "a leaf shows its kind")
    check("initial: route_planned" in browser.evaluate(row("deliver/drive_route") + ".textContent"),
          "a node shows its conditions")
    flag_before = browser.evaluate(
        "document.querySelector('#flags tr[data-flag=\"route_planned\"] .value').textContent")
    check(flag_before == "false", "route_planned starts false")
    # Step until the route planner failed: one tick a click.
    for _ in range(40):
        if browser.evaluate(row("deliver/plan_route") + ".querySelector('.state').textContent") == "failed":
            break
        browser.evaluate("document.getElementById('step').click()")
        time.sleep(0.15)
    check(browser.evaluate(row("deliver/plan_route") + ".querySelector('.reason').textContent")
          == "operation", "the failed leaf shows its reason")
    inserted = browser.wait_for(row("deliver/replan_route") + " && " + row("deliver/replan_route")
                                + ".querySelector('.inserted').dataset.step",
                                "the inserted macro under its node")
    check(inserted in ("goal", "regression", "random"), f"the inserted macro names its step ({inserted})")
    check(browser.evaluate(row("deliver/replan_route/plan_route") + " !== null"),
          "the macro's own nodes appear under the instance")
    browser.evaluate("document.getElementById('pause').click()")  # resume
    browser.wait_for("document.body.dataset.state === 'ended'", "the end of the run")
    check(browser.evaluate(
        "document.querySelector('#flags tr[data-flag=\"route_planned\"] .value').textContent")
        == "true", "the flags table changed")
    check("deliver/replan_route/plan_route" in browser.evaluate(
        "document.querySelector('#flags tr[data-flag=\"route_planned\"] .by').textContent"),
        "the flags table says who changed the flag")
    check("mission succeeded" in browser.evaluate("document.getElementById('status').textContent"),
          "the page shows the mission's outcome")
    check(browser.evaluate("document.querySelectorAll('#timeline li').length") > 10,
          "the timeline lists the events")
    browser.screenshot(os.path.join(shots, "monitor-live.png"))
    check(run.wait() == 0, "the watched run succeeds")
    check(trace_is_complete(read_trace(trace)), "the watched run's trace is complete")
    return trace


def hallway_run(marie, browser, shots):
    """The hallway world: its map, the robot's path and the sonar echoes."""
    run = Marie([marie, "run", os.path.join("examples", "hallway", "hallway.plan"), "--world",
                 "hallway", "--seed", "1", "--quiet", "--monitor", "0",
                 "--monitor-control", "--monitor-paused"], "monitor at")
    browser.open(run.url)
    browser.wait_for("document.body.dataset.state === 'paused'", "the paused hallway run")
    check(not browser.evaluate("document.getElementById('map-panel').hidden"), "the hallway's map")
    browser.evaluate("document.getElementById('pause').click()")  # resume
    browser.wait_for("+document.getElementById('map').dataset.pathPoints > 10",
                     "the robot's path on the map")
    browser.wait_for("+document.getElementById('map').dataset.echoes > 0", "sonar echoes on the map")
    browser.wait_for("document.body.dataset.state === 'ended'", "the end of the hallway run", 60)
    browser.screenshot(os.path.join(shots, "monitor-hallway.png"))
    run.wait(60)


def replay(marie, browser, shots, trace):
    """`marie monitor TRACE PLAN`: the same page, with a time slider."""
    # From the trace's folder: the page's title is the trace's name as given.
    server = Marie([marie, "monitor", os.path.basename(trace),
                    os.path.join(REPO, QUICKSTART, "delivery.plan"), "--listen", "0"], "at",
                   cwd=os.path.dirname(trace))
    browser.open(server.url)
    browser.wait_for("document.body.dataset.replayReady === 'yes'", "the replay")
    check(not browser.evaluate("document.getElementById('replay').hidden"), "the slider is shown")
    check(browser.evaluate("document.getElementById('controls').hidden"), "a replay has no controls")
    end = int(browser.evaluate("document.getElementById('slider').max"))
    check(end > 10000, f"the slider spans the run ({end} ms)")

    def slide(ms):
        browser.evaluate(f"(() => {{ const s = document.getElementById('slider'); s.value = {ms};"
                         f" s.dispatchEvent(new Event('input')); }})()")

    slide(500)
    check(browser.evaluate(row("deliver/plan_route") + ".querySelector('.state').textContent")
          == "running", "at 0.5 s the route planner is running")
    check(browser.evaluate(row("deliver/replan_route")) is None, "at 0.5 s nothing is inserted yet")
    slide(end)
    check(browser.evaluate(row("deliver/plan_route") + ".querySelector('.reason').textContent")
          == "operation", "the replay shows the failure's reason")
    check(browser.evaluate(row("deliver/replan_route") + " && " + row("deliver/replan_route")
                           + ".querySelector('.inserted') !== null"),
          "the replay shows the inserted macro under its node")
    check(browser.evaluate(
        "document.querySelector('#flags tr[data-flag=\"delivered\"] .value').textContent") == "true",
        "the replay's flags table at the end")
    browser.screenshot(os.path.join(shots, "monitor-replay.png"))
    slide(0)  # back again: the state is rebuilt
    check(browser.evaluate(row("deliver/replan_route")) is None, "sliding back removes the insertion")
    server.process.send_signal(signal.SIGINT)
    check(server.wait() == 0, "marie monitor ends on Ctrl-C with status 0")


def pause_step_stop(marie, browser, folder):
    """Control from the page: time stops while paused, a step is one tick,
    stop is Ctrl-C's clean stop and the trace stays complete."""
    trace = os.path.join(folder, "stopped.jsonl")
    run = Marie([marie, "run", os.path.join(QUICKSTART, "delivery.plan"), "--world",
                 os.path.join(QUICKSTART, "delivery.world"), "--quiet", "--trace", trace,
                 "--realtime", "--monitor", "0", "--monitor-control", "--monitor-paused"], "monitor at")
    browser.open(run.url)
    browser.wait_for("document.body.dataset.state === 'paused'", "the paused run")
    time.sleep(0.5)
    check(browser.evaluate("document.getElementById('clock').textContent") == "0.00 s",
          "paused: simulated time stands still")
    browser.evaluate("document.getElementById('step').click()")
    browser.wait_for("document.getElementById('clock').textContent === '0.10 s'", "one tick's step")
    time.sleep(0.5)
    check(browser.evaluate("document.getElementById('clock').textContent") == "0.10 s",
          "after a step the run is paused again")
    browser.evaluate("document.getElementById('pause').click()")  # resume, in real time
    browser.wait_for("document.body.dataset.state === 'live'", "the resumed run")
    browser.evaluate("document.getElementById('pause').click()")  # pause again
    browser.wait_for("document.body.dataset.state === 'paused'", "the pause")
    browser.evaluate("document.getElementById('stop').click()")
    check(run.wait() == 130, "stop from the page exits as Ctrl-C does (130)")
    events = read_trace(trace)
    check(trace_is_complete(events), "the stopped run's trace is complete")
    check(events and events[-1].get("reason") == "interrupted",
          "the stopped run's mission event says `interrupted`")


def server_robustness(marie, folder):
    """Bad requests, a control request without --monitor-control, a client
    that never reads: the run goes on and ends."""
    run = Marie([marie, "run", os.path.join(QUICKSTART, "delivery.plan"), "--world",
                 os.path.join(QUICKSTART, "delivery.world"), "--quiet", "--realtime",
                 "--max-time", "2s", "--monitor", "0"], "monitor at")
    host, port = re.match(r"http://([^:/]+):(\d+)/", run.url).groups()
    check(run.post("pause") == 403, "control is refused without --monitor-control")
    try:
        urllib.request.urlopen(run.url + "no/such/page", timeout=DEADLINE)
        fail("an unknown path is answered")
    except urllib.error.HTTPError as e:
        check(e.code == 404, f"an unknown path is a 404 ({e.code})")
    garbage = socket.create_connection((host, int(port)), timeout=DEADLINE)
    garbage.sendall(b"\x00\xff NOT HTTP AT ALL\r\n\r\n" * 50)
    garbage.close()
    stalled = socket.create_connection((host, int(port)), timeout=DEADLINE)
    stalled.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    stalled.sendall(f"GET /api/events HTTP/1.1\r\nHost: {host}\r\n\r\n".encode())
    half = socket.create_connection((host, int(port)), timeout=DEADLINE)
    half.sendall(b"GET /api/state HTTP/1.1\r\nHost: x\r\n")  # never finished
    structure = json.load(urllib.request.urlopen(run.url + "api/structure", timeout=DEADLINE))
    check(structure["mode"] == "live" and not structure["control"], "the structure of a live run")
    check(run.wait() == 1, "the run ends (at --max-time) although a client never reads")
    stalled.close()
    half.close()


def generate_plan(path, nodes, branching=10, kinds=("and", "or")):
    """A tree of `nodes` nodes, the composites' kinds alternating by depth."""
    out = ["operation act(k: int);", "mission big {"]
    count = [1]

    def emit(budget, depth, indent):
        kids = min(branching, budget)
        if kids == 0:
            return
        base, extra = divmod(budget - kids, kids)
        for i in range(kids):
            sub = base + (1 if i < extra else 0)
            k = count[0]
            count[0] += 1
            pad = "  " * indent
            if sub == 0:
                out.append(f"{pad}simple act(k: {k});")
            else:
                out.append(f"{pad}{kinds[depth % 2]} n{k} {{")
                emit(sub, depth + 1, indent + 1)
                out.append(f"{pad}}}")

    emit(nodes - 1, 1, 1)
    out.append("}")
    with open(path, "w") as f:
        f.write("\n".join(out) + "\n")


def peak_memory_kib(pid):
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


def load(marie, browser, folder):
    """A 100,000-node tree stays usable, and a run of 10,000 events with a
    client that never reads keeps the server's memory bounded."""
    big = os.path.join(folder, "big.plan")
    world = os.path.join(folder, "slow.world")
    generate_plan(big, 100_000, kinds=("and", "and"))  # runs long: every leaf in turn
    with open(world, "w") as f:
        f.write("world slow {\n  act -> ok after 100 ms;\n}\n")
    trace = os.path.join(folder, "big.jsonl")
    run = Marie([marie, "run", big, "--world", world, "--quiet", "--trace", trace, "--monitor", "0",
                 "--monitor-control", "--monitor-paused"], "monitor at")
    began = time.time()
    browser.open(run.url)
    browser.wait_for("document.body.dataset.state === 'paused'", "the 100,000-node tree", 60)
    print(f"load: the 100,000-node page is ready in {time.time() - began:.1f} s")
    rows = browser.evaluate("document.querySelectorAll('#tree .row').length")
    check(0 < rows <= 3000, f"the page draws a bounded part of the tree ({rows} rows)")
    # Search a node deep in the tree and reveal it.
    last = browser.evaluate("model.nodes[model.nodes.length - 1].path")
    browser.evaluate(f"(() => {{ const s = document.getElementById('search'); s.value = "
                     f"{json.dumps(last.split('/')[-2])}; s.dispatchEvent(new Event('input')); }})()")
    browser.wait_for("document.querySelector('#results li[data-id]') !== null", "search results")
    browser.evaluate("document.querySelector('#results li[data-id]').click()")
    check(browser.evaluate("document.querySelector('.row.found') !== null"),
          "a found node is revealed in the tree")
    browser.evaluate("document.getElementById('pause').click()")  # resume
    # Host-side flood: 10,000 events, the page keeps answering.
    slowest = 0.0
    until = time.time() + 60
    while time.time() < until:
        t0 = time.time()
        count = browser.evaluate("model.timeline.length + +document.body.dataset.seq")
        slowest = max(slowest, time.time() - t0)
        if count and int(browser.evaluate("+document.body.dataset.seq")) > 200:
            break
        time.sleep(0.2)
    check(slowest < 5, f"the page answers while the big run streams (slowest {slowest:.2f} s)")
    print(f"load: slowest page answer during the 100,000-node run: {slowest:.3f} s")
    peak = peak_memory_kib(run.process.pid)
    browser.evaluate("document.getElementById('stop').click()")
    check(run.wait(60) == 130, "the big run stops from the page")
    check(trace_is_complete(read_trace(trace)), "the big run's trace is complete")
    print(f"load: peak memory of marie with the 100,000-node tree: {peak // 1024} MiB")

    # 10,000 events, one client reading and one that never reads.
    events_plan = os.path.join(folder, "events.plan")
    generate_plan(events_plan, 5_500, kinds=("and", "and"))
    fast = os.path.join(folder, "fast.world")
    with open(fast, "w") as f:
        f.write("world fast {\n  act -> ok after 100 ms;\n}\n")
    alone_trace = os.path.join(folder, "alone.jsonl")
    alone = start([marie, "run", events_plan, "--world", fast, "--quiet", "--trace", alone_trace])
    baseline = 0
    while alone.poll() is None:
        baseline = max(baseline, peak_memory_kib(alone.pid))
        time.sleep(0.05)
    watched_trace = os.path.join(folder, "watched.jsonl")
    run = Marie([marie, "run", events_plan, "--world", fast, "--quiet", "--trace", watched_trace,
                 "--monitor", "0", "--monitor-control", "--monitor-paused"], "monitor at")
    host, port = re.match(r"http://([^:/]+):(\d+)/", run.url).groups()
    stalled = socket.create_connection((host, int(port)), timeout=DEADLINE)
    stalled.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    stalled.sendall(f"GET /api/events HTTP/1.1\r\nHost: {host}\r\n\r\n".encode())
    browser.open(run.url)
    browser.wait_for("document.body.dataset.state === 'paused'", "the paused 10,000-event run")
    browser.evaluate("document.getElementById('pause').click()")  # resume
    peak = 0
    until = time.time() + 60
    while run.process.poll() is None and time.time() < until:
        peak = max(peak, peak_memory_kib(run.process.pid))
        time.sleep(0.05)
    check(run.wait(60) == 0, "the 10,000-event run ends although a client never reads")
    stalled.close()
    count = len(read_trace(watched_trace))
    check(count >= 10_000, f"the run has 10,000 events ({count})")
    browser.wait_for("document.body.dataset.state === 'ended'", "the end of the 10,000-event run")
    check(browser.evaluate("model.mission && model.mission.outcome") == "success",
          "the page saw the whole 10,000-event run")
    print(f"load: {count} events; peak memory {peak // 1024} MiB watched, {baseline // 1024} MiB alone")
    check(peak - baseline < 64 * 1024,
          f"the monitor holds a bounded amount ({(peak - baseline) // 1024} MiB over the run alone)")


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    marie = os.path.abspath(sys.argv[1])
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        if os.environ.get("CI") == "true":
            print("FAIL: chromium is not installed (tools/install-deps installs it)")
            return 1
        print("monitor: SKIPPED: chromium is not installed (Debian's `chromium`; "
              "tools/install-deps installs it)")
        return 0
    shots_env = os.environ.get("MARIE_SCREENSHOTS")
    global FOLDER

    def stopped(number, frame):  # SIGTERM (a timeout) cleans up as Ctrl-C does
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, stopped)
    with tempfile.TemporaryDirectory() as folder:
        FOLDER = folder
        shots = os.path.abspath(shots_env) if shots_env else folder
        os.makedirs(shots, exist_ok=True)
        passed = failed = 0
        state = {"trace": None}
        cases = [
            ("server_robustness", lambda b: server_robustness(marie, folder)),
            ("live_run", lambda b: state.update(trace=live_run(marie, b, shots, folder))),
            ("replay", lambda b: replay(marie, b, shots, state["trace"])),
            ("pause_step_stop", lambda b: pause_step_stop(marie, b, folder)),
            ("hallway_run", lambda b: hallway_run(marie, b, shots)),
            ("load", lambda b: load(marie, b, folder)),
        ]
        try:
            browser = Browser(chromium, folder)
            for name, case in cases:
                before = len(FAILURES)
                began = time.time()
                try:
                    case(browser)
                except Exception as e:  # a broken page or browser fails the case, not the suite
                    fail(f"{name}: {type(e).__name__}: {e}")
                finally:
                    for p in PROCESSES:  # nothing of one case outlives it but the browser
                        if p is not browser.process and p.poll() is None:
                            os.killpg(p.pid, signal.SIGKILL)
                ok = len(FAILURES) == before
                passed += ok
                failed += not ok
                print(f"{'ok' if ok else 'FAILED'}: {name} ({time.time() - began:.1f} s)")
        except (Exception, KeyboardInterrupt) as e:
            fail(f"the browser: {type(e).__name__}: {e}")
            failed += 1
        finally:
            kill_all()
    print(f"{passed} passed, {failed} failed")
    return 1 if FAILURES else 0


if __name__ == "__main__":
    sys.exit(main())
