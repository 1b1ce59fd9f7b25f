#!/usr/bin/env python3
"""The installed package as a robot program uses it (docs/embedding.md):
installs MARIE from this build into a temporary prefix, copies
examples/embed out of the tree, configures, builds and runs it against that
prefix with find_package(marie), once on the plan and once on its IR, once
watched by the library's live monitor (a page's requests: the structure,
resume), and builds it again with pkg-config. Also checks that no path of the source tree
is compiled into what was installed."""
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import urllib.request

marie = os.path.abspath(sys.argv[1])
build_dir = os.path.dirname(marie)
root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
results = []


def check(name, ok, detail=""):
    results.append(ok)
    print(("ok   " if ok else "FAIL ") + name + ("" if ok else f": {detail}"))
    return ok


def run(command, **kwargs):
    return subprocess.run(command, capture_output=True, text=True, timeout=600, **kwargs)


def cache_value(name):
    """A variable of this build's CMake cache (the sanitizer flags of the asan preset)."""
    with open(os.path.join(build_dir, "CMakeCache.txt"), encoding="utf-8") as f:
        for line in f:
            match = re.match(rf"{name}:[A-Z]+=(.*)$", line.strip())
            if match:
                return match.group(1)
    return ""


# docs/embedding.md shows the example whole: the same files as the test builds.
with open(os.path.join(root, "docs", "embedding.md"), encoding="utf-8") as f:
    doc = f.read()
for name, fence in [("delivery_robot.cpp", "cpp"), ("CMakeLists.txt", "cmake")]:
    with open(os.path.join(root, "examples", "embed", name), encoding="utf-8") as f:
        text = f.read()
    check(f"docs/embedding.md shows examples/embed/{name} as it is",
          f"`examples/embed/{name}`:\n\n```{fence}\n{text}```" in doc)

with tempfile.TemporaryDirectory() as tmp:
    prefix = os.path.join(tmp, "prefix")
    install = run(["cmake", "--install", build_dir, "--prefix", prefix])
    if not check("cmake --install into a temporary prefix", install.returncode == 0,
                 install.stderr):
        sys.exit(1)
    for path in ["include/marie/marie.hpp", "include/marie/mission.hpp",
                 "include/marie/version.hpp", "lib/cmake/marie/marieConfig.cmake",
                 "lib/cmake/marie/marieConfigVersion.cmake", "lib/pkgconfig/marie.pc",
                 "lib/libmarie_runtime.a", "bin/marie",
                 "share/marie/stdlib_macros/hallway.macro",
                 "share/marie/examples/quickstart/delivery.plan"]:
        check(f"installed {path}", os.path.exists(os.path.join(prefix, path)))
    installed_headers = os.listdir(os.path.join(prefix, "include"))
    check("only the public headers are installed", installed_headers == ["marie"],
          str(installed_headers))

    # No absolute path of the source tree in an installed library or program.
    # A sanitizer build is the exception: GCC's instrumentation records the
    # full source path for its reports, whatever -ffile-prefix-map says.
    flags = cache_value("CMAKE_CXX_FLAGS")
    if "-fsanitize" not in flags:
        source = root.encode()
        leaks = []
        for folder in ["bin", "lib"]:
            for dirpath, _, files in os.walk(os.path.join(prefix, folder)):
                for name in files:
                    with open(os.path.join(dirpath, name), "rb") as f:
                        if source in f.read():
                            leaks.append(os.path.join(dirpath, name))
        check("no source-tree path in the installed files", not leaks, ", ".join(leaks))

    # The installed command finds its data beside itself.
    plan = os.path.join(prefix, "share", "marie", "examples", "quickstart", "delivery.plan")
    world = os.path.join(prefix, "share", "marie", "examples", "quickstart", "delivery.world")
    hallway = os.path.join(prefix, "share", "marie", "examples", "hallway", "hallway.plan")
    env = {k: v for k, v in os.environ.items() if k != "MARIE_DATA_DIR"}
    installed = os.path.join(prefix, "bin", "marie")
    checked = run([installed, "check", hallway], env=env)
    check("the installed marie finds the installed standard macros", checked.returncode == 0,
          checked.stderr)

    # The example, copied out of the tree, against the prefix.
    example = os.path.join(tmp, "embed")
    shutil.copytree(os.path.join(root, "examples", "embed"), example)
    configure = run(["cmake", "-S", example, "-B", os.path.join(example, "build"),
                     f"-DCMAKE_PREFIX_PATH={prefix}", f"-DCMAKE_CXX_FLAGS={flags}",
                     "-DCMAKE_BUILD_TYPE=Debug"])
    if not check("examples/embed configures with find_package(marie 0.2)",
                 configure.returncode == 0, configure.stdout + configure.stderr):
        sys.exit(1)
    build = run(["cmake", "--build", os.path.join(example, "build")])
    if not check("examples/embed builds", build.returncode == 0, build.stdout + build.stderr):
        sys.exit(1)
    robot = os.path.join(example, "build", "delivery_robot")

    trace = os.path.join(tmp, "robot.jsonl")
    ran = run([robot, plan, "--trace", trace], env=env)
    out = ran.stdout
    check("the embedded mission delivers the parcel", ran.returncode == 0 and
          "mission deliver succeeded" in out and "robot at 4.0 m" in out, out + ran.stderr)
    check("the planner repaired the failed route request and the interrupted drive",
          "planner inserts replan_route" in out and "planner inserts let_pass" in out and
          "planner inserts drive_rest" in out, out)
    with open(trace, encoding="utf-8") as f:
        lines = f.read().splitlines()
    check("the trace file ends with the mission event",
          bool(lines) and '"event":"mission"' in lines[-1] and '"outcome":"success"' in lines[-1],
          lines[-1:] if lines else "empty")

    # The library's live monitor (docs/monitor.md): the robot waits for the page to resume it.
    watched = subprocess.Popen([robot, plan, "--monitor", "0", "--monitor-paused"], env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               start_new_session=True)
    try:
        line = watched.stderr.readline()
        served = re.search(r"monitor at (http://\S+/)", line)
        if check("the robot serves the monitor's page", served is not None, line):
            url = served.group(1)
            structure = json.load(urllib.request.urlopen(url + "api/structure", timeout=30))
            check("the page sees the robot's mission", structure["tree"][0][1] == "deliver" and
                  structure["control"], structure)
            page = urllib.request.urlopen(url, timeout=30).read().decode()
            check("the page is built into the installed library", "monitor.js" in page, page[:200])
            urllib.request.urlopen(urllib.request.Request(url + "api/control?do=resume",
                                                          data=b"", method="POST"), timeout=30)
        watched_out, watched_err = watched.communicate(timeout=120)
        check("the watched robot delivers as the unwatched one",
              watched.returncode == 0 and watched_out == out, watched_out + watched_err)
    finally:
        if watched.poll() is None:
            watched.kill()
            watched.wait()

    # The same plan compiled elsewhere: the robot reads its IR.
    ir = os.path.join(tmp, "delivery.json")
    compiled = run([marie, "compile", plan, "--emit", "ir", "-o", ir])
    check("marie compile --emit ir", compiled.returncode == 0, compiled.stderr)
    from_ir = run([robot, ir], env=env)
    check("the robot runs the IR as it runs the plan", from_ir.returncode == 0 and
          from_ir.stdout == out, from_ir.stdout + from_ir.stderr)
    broken = os.path.join(tmp, "broken.json")
    with open(broken, "w", encoding="utf-8") as f:
        f.write(open(ir, encoding="utf-8").read().replace('"kind": "and"', '"kind": "loop"', 1))
    refused = run([robot, broken], env=env)
    check("a damaged IR file is refused with its place", refused.returncode == 2 and
          "nodes[0]: unknown node kind `loop`" in refused.stderr, refused.stderr)

    # pkg-config gives what a plain Makefile needs.
    if shutil.which("pkg-config"):
        pc_env = dict(env, PKG_CONFIG_PATH=os.path.join(prefix, "lib", "pkgconfig"))
        pc = run(["pkg-config", "--cflags", "--libs", "marie"], env=pc_env)
        check("pkg-config knows marie", pc.returncode == 0, pc.stderr)
        binary = os.path.join(tmp, "robot_pc")
        cxx = run(["c++", "-std=c++20", *flags.split(), os.path.join(example, "delivery_robot.cpp"),
                   "-o", binary, *pc.stdout.split(), "-lfmt"])
        check("the example builds with pkg-config's flags", cxx.returncode == 0, cxx.stderr)
        if cxx.returncode == 0:
            again = run([binary, plan], env=env)
            check("and runs the same", again.stdout == out, again.stdout + again.stderr)

passed = sum(results)
print(f"{passed} passed, {len(results) - passed} failed")
sys.exit(0 if all(results) else 1)
