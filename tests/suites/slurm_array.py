#!/usr/bin/env python3
"""`marie experiment --shard auto` on a real Slurm cluster: starts munged,
slurmctld and slurmd on localhost with their own key, sockets, ports and
state in a temporary folder, submits examples/slurm/experiment.sbatch (the
script docs/experiment.md shows) as its 4-task job array, waits for it,
merges the shards and checks that the merged summary equals one
single-machine run of the same trials (all but the measured timings). Every
daemon it started is stopped, whatever happens.

Skips (exit 0, saying so) only when the Slurm or MUNGE programs are not
installed; tools/install-deps installs them.

Usage: python3 tests/suites/slurm_array.py PATH/TO/marie   (from the repo root)
"""
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

SCRIPT = "examples/slurm/experiment.sbatch"
PROGRAMS = ("munged", "mungekey", "slurmctld", "slurmd", "sbatch", "sinfo", "scancel")
TIMING_KEYS = ("planner_time_s", "wall_time_s")
TRIALS = "2"
DEADLINE_S = 150


def find(program):
    return shutil.which(program) or next(
        (p for p in (f"/usr/sbin/{program}", f"/usr/bin/{program}") if os.access(p, os.X_OK)), None)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Cluster:
    """A single-node Slurm cluster in `folder`; stop() ends every daemon it started."""

    def __init__(self, folder):
        self.folder = folder
        self.daemons = []  # Popen of each daemon, stopped in reverse order
        self.env = dict(os.environ)
        self.conf = os.path.join(folder, "slurm.conf")
        self.env["SLURM_CONF"] = self.conf
        for key in [k for k in self.env if k.startswith("SLURM_") and k != "SLURM_CONF"]:
            del self.env[key]

    def path(self, *parts):
        return os.path.join(self.folder, *parts)

    def start(self):
        munge = self.path("munge")
        os.makedirs(munge, mode=0o700)
        key = os.path.join(munge, "munge.key")
        subprocess.run([find("mungekey"), "--create", "--keyfile", key], check=True,
                       capture_output=True, timeout=30)
        os.chmod(key, 0o600)
        self.socket = os.path.join(munge, "munge.socket")
        self.daemons.append(subprocess.Popen(
            [find("munged"), "--foreground", "--force", f"--socket={self.socket}",
             f"--key-file={key}", f"--pid-file={munge}/munged.pid", f"--log-file={munge}/munged.log",
             f"--seed-file={munge}/munged.seed"],
            stdout=subprocess.DEVNULL, stderr=open(self.path("munged.err"), "w")))
        self.wait_for(lambda: os.path.exists(self.socket), "munged's socket", self.path("munged.err"))
        for folder in ("state", "spool"):
            os.makedirs(self.path(folder))
        with open(self.path("plugstack.conf"), "w"):
            pass
        host = socket.gethostname().split(".")[0]
        cpus = os.cpu_count() or 1
        with open(self.conf, "w") as f:
            f.write(f"""ClusterName=mariecheck
SlurmctldHost={host}(127.0.0.1)
SlurmctldPort={free_port()}
SlurmdPort={free_port()}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket={self.socket}
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
ReturnToService=2
PlugStackConfig={self.path("plugstack.conf")}
StateSaveLocation={self.path("state")}
SlurmdSpoolDir={self.path("spool")}
SlurmctldPidFile={self.path("slurmctld.pid")}
SlurmdPidFile={self.path("slurmd.pid")}
SlurmctldLogFile={self.path("slurmctld.log")}
SlurmdLogFile={self.path("slurmd.log")}
SlurmctldTimeout=30
SlurmdTimeout=30
NodeName={host} NodeAddr=127.0.0.1 CPUs={cpus} State=UNKNOWN
PartitionName=check Nodes={host} Default=YES MaxTime=INFINITE State=UP
""")
        self.daemons.append(subprocess.Popen(
            [find("slurmctld"), "-D", "-c", "-f", self.conf], env=self.env,
            stdout=subprocess.DEVNULL, stderr=open(self.path("slurmctld.err"), "w")))
        self.daemons.append(subprocess.Popen(
            [find("slurmd"), "-D", "-N", host, "-f", self.conf], env=self.env,
            stdout=subprocess.DEVNULL, stderr=open(self.path("slurmd.err"), "w")))
        self.wait_for(self.node_idle, "the node to be idle", self.path("slurmd.log"))

    def node_idle(self):
        for daemon in self.daemons:
            if daemon.poll() is not None:
                raise AssertionError(f"{daemon.args[0]} exited with {daemon.returncode}: "
                                     f"{self.logs()}")
        result = subprocess.run([find("sinfo"), "-h", "-o", "%T"], env=self.env,
                                capture_output=True, text=True, timeout=20)
        return result.returncode == 0 and result.stdout.strip() == "idle"

    def wait_for(self, ready, what, log, seconds=40):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            if ready():
                return
            time.sleep(0.3)
        raise AssertionError(f"no {what} after {seconds} s: {self.logs()}")

    def logs(self):
        text = ""
        for name in ("munged.err", "slurmctld.err", "slurmctld.log", "slurmd.err", "slurmd.log"):
            try:
                with open(self.path(name), errors="replace") as f:
                    tail = f.read()[-1500:]
                text += f"\n--- {name}\n{tail}"
            except OSError:
                pass
        return text

    def stop(self):
        if any(d.poll() is None for d in self.daemons) and find("scancel"):
            subprocess.run([find("scancel"), "--full", "--user=root"], env=self.env,
                           capture_output=True, timeout=20)
        for daemon in reversed(self.daemons):
            if daemon.poll() is None:
                daemon.send_signal(signal.SIGTERM)
                try:
                    daemon.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    daemon.kill()
                    daemon.wait(timeout=10)
        self.daemons.clear()


def without_timing(summary):
    for point in summary["points"]:
        for s in point["strategies"].values():
            for key in TIMING_KEYS:
                s.pop(key, None)
    return summary


def check(condition, message):
    if not condition:
        raise AssertionError(message)


def run_array(marie, cluster, work):
    shards = os.path.join(work, "shards")
    env = dict(cluster.env, MARIE=marie, TRIALS=TRIALS, PLANNERS="marie2001", SHARDS=shards)
    submitted = subprocess.run(
        [find("sbatch"), "--wait", "--parsable", f"--chdir={os.getcwd()}",
         f"--output={work}/task-%a.log", "--export=ALL", os.path.abspath(SCRIPT)],
        env=env, capture_output=True, text=True, timeout=DEADLINE_S)
    logs = ""
    for name in sorted(os.listdir(work)):
        if name.startswith("task-"):
            with open(os.path.join(work, name), errors="replace") as f:
                logs += f"\n--- {name}\n{f.read()[-1500:]}"
    check(submitted.returncode == 0,
          f"sbatch --wait exit {submitted.returncode}: {submitted.stderr.strip()}{logs}"
          f"{cluster.logs()}")
    files = sorted(os.path.join(shards, f) for f in os.listdir(shards))
    check(len(files) == 4, f"{len(files)} shard files, expected 4: {files}{logs}")
    for path in files:
        with open(path) as f:
            document = json.load(f)
        check(document["shard"][1] == 4, f"{path}: shard {document['shard']}")
    check(sorted(json.load(open(p))["shard"][0] for p in files) == [1, 2, 3, 4],
          "the tasks did not take shards 1 to 4")
    merged = subprocess.run([marie, "experiment", "merge", *files, "--format", "json"],
                            capture_output=True, text=True, timeout=60)
    check(merged.returncode == 0, f"merge exit {merged.returncode}: {merged.stderr.strip()}")
    return json.loads(merged.stdout), files


def single_run(marie):
    """The script's experiment on this machine, in one process."""
    with open(SCRIPT) as f:
        text = f.read()
    check("--set look_ahead=0.6,0.75,0.9 --set obstacle_growth=0.3,0.4" in text,
          f"{SCRIPT} changed its sweep: update this test")
    result = subprocess.run(
        [marie, "experiment", "examples/hallway/hallway.plan", "--world", "hallway", "--trials",
         TRIALS, "--planner", "marie2001", "--seed", "1", "--set",
         "look_ahead=0.6,0.75,0.9", "--set", "obstacle_growth=0.3,0.4", "--format", "json"],
        capture_output=True, text=True, timeout=DEADLINE_S)
    check(result.returncode == 0, f"single run exit {result.returncode}: {result.stderr.strip()}")
    return json.loads(result.stdout)


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    marie = os.path.abspath(sys.argv[1])
    # The docs show the very script this suite submits.
    with open(SCRIPT, encoding="utf-8") as f, open("docs/experiment.md", encoding="utf-8") as d:
        if f"```bash\n{f.read()}```" not in d.read():
            print(f"FAIL slurm_array: docs/experiment.md does not show {SCRIPT} as it is")
            return 1
    missing = [p for p in PROGRAMS if find(p) is None]
    if missing:
        print(f"SKIP slurm_array: not installed: {', '.join(missing)} "
              "(tools/install-deps installs slurm-wlm and munge)")
        return 0
    if os.geteuid() != 0:
        print("SKIP slurm_array: slurmd must run as root here (the suite runs as root in CI)")
        return 0
    # A SIGTERM (a test runner's timeout) still stops the daemons below.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(1))
    folder = tempfile.mkdtemp(prefix="marie-slurm-")
    cluster = Cluster(folder)
    try:
        began = time.monotonic()
        cluster.start()
        started = time.monotonic()
        work = os.path.join(folder, "work")
        os.makedirs(work)
        merged, files = run_array(marie, cluster, work)
        ran = time.monotonic()
        single = single_run(marie)
        check(len(single["points"]) == 6, f"{len(single['points'])} points")
        check(without_timing(merged) == without_timing(single),
              "the merged shards of the job array differ from the single run")
        trials = sum(s["trials"] for p in merged["points"] for s in p["strategies"].values())
        print(f"PASS slurm_array: 4 array tasks, {len(files)} shards, {trials} trials over "
              f"{len(merged['points'])} points merge into the single run (cluster up in "
              f"{started - began:.1f} s, array {ran - started:.1f} s, single run "
              f"{time.monotonic() - ran:.1f} s)")
        return 0
    except (AssertionError, subprocess.SubprocessError, OSError, json.JSONDecodeError) as e:
        print(f"FAIL slurm_array: {e}")
        return 1
    finally:
        cluster.stop()
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
