#!/usr/bin/env python3
"""A small external world speaking the MARIE world protocol (docs/world-protocol.md),
used by the unit tests of the `exec:` world.

usage: protocol_world.py MODE [PIDFILE [LOGFILE]]

The world: `wait` finishes ok at once; `drive` finishes ok 1 s after its start;
`plan_path` finishes at once, ok only when its `target` is `p2`; the sensor
`obstacle` starts false and turns true at 0.5 s. MODE makes it misbehave:
  normal     follows the protocol
  crash      exits with status 3 on the first tick
  hang       stops answering on the first tick
  flood      answers the first tick with sensor events forever, never `done`
  malformed  answers the first start with a line that is not JSON
  unknown    answers the first start with a message type the protocol lacks
  badflag    answers the first tick with a sensor the plan does not have
  badid      answers the first tick with a finished operation never started
  version    greets with protocol version 99
  pausable   announces `pause` in its hello (`requests`) and answers
             `pause` and `resume` with `done`
  pauseerror announces `pause` and answers it with an `error`
  pausehang  announces `pause` and stops answering on it
PIDFILE receives this process's id; LOGFILE every line received, as received.
"""
import json
import os
import sys
import time

mode = sys.argv[1] if len(sys.argv) > 1 else "normal"
if len(sys.argv) > 2:
    with open(sys.argv[2], "w") as f:
        f.write(str(os.getpid()))
log = open(sys.argv[3], "w") if len(sys.argv) > 3 else None

running = {}  # id -> (finish time in ms, ok)
obstacle_due = 500
ticks = starts = 0


def send(message):
    sys.stdout.write(json.dumps(message) + "\n")


def report_due(now):
    global obstacle_due
    if obstacle_due is not None and obstacle_due <= now:
        send({"type": "sensor", "flag": "obstacle", "value": True})
        obstacle_due = None
    for op_id, (finish, ok) in sorted(running.items(), key=lambda item: (item[1][0], item[0])):
        if finish <= now:
            send({"type": "finished", "id": op_id, "ok": ok})
            del running[op_id]


for line in sys.stdin:
    if log:
        log.write(line)
        log.flush()
    message = json.loads(line)
    kind = message["type"]
    if kind == "hello":
        hello = {"type": "hello", "version": 99 if mode == "version" else 1, "name": "protocol_world"}
        if mode in ("pausable", "pauseerror", "pausehang"):
            hello["requests"] = ["pause"]
        send(hello)
        send({"type": "sensor", "flag": "obstacle", "value": False})
    elif kind == "tick":
        ticks += 1
        if ticks == 1 and mode == "crash":
            sys.exit(3)
        if ticks == 1 and mode == "hang":
            time.sleep(60)
        while ticks == 1 and mode == "flood":
            send({"type": "sensor", "flag": "obstacle", "value": True})
        if ticks == 1 and mode == "badflag":
            send({"type": "sensor", "flag": "no_such_sensor", "value": True})
        if ticks == 1 and mode == "badid":
            send({"type": "finished", "id": 4242, "ok": True})
        report_due(message["ms"])
    elif kind == "start":
        starts += 1
        if starts == 1 and mode == "malformed":
            sys.stdout.write("{this is not json\n")
        if starts == 1 and mode == "unknown":
            send({"type": "teleport", "to": "p2"})
        operation, now = message["operation"], message["ms"]
        if operation == "drive":
            running[message["id"]] = (now + 1000, True)
        elif operation == "plan_path":
            running[message["id"]] = (now, message["args"]["target"] == "p2")
        else:
            running[message["id"]] = (now, True)
        report_due(now)
    elif kind == "abort":
        running.pop(message["id"], None)
    elif kind == "pause" and mode == "pauseerror":
        send({"type": "error", "message": "the motors do not answer"})
    elif kind == "pause" and mode == "pausehang":
        time.sleep(60)
    elif kind == "halt":
        send({"type": "done"})
        sys.stdout.flush()
        break
    send({"type": "done"})
    sys.stdout.flush()
