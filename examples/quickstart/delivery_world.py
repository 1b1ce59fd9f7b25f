#!/usr/bin/env python3
"""An exec world for delivery.plan with random faults (docs/world-protocol.md).

The route planner sometimes finds no route, people step in front of the robot
while it drives, a drive sometimes ends in a blocked corridor, and the
hand-over sometimes fails. Every draw comes from a
generator seeded with the `seed` of the runtime's `hello`, so a run repeats
exactly with the same seed and two trials of `marie experiment` differ.

Parameters (`--set NAME=VALUE`, sent in `hello`):
  route_failure   share of plan_route calls that find no route (default 0.3)
  person_rate     people stepping in front per second of driving (default 0.05)
  block_rate      blocked corridors (the drive fails) per second of driving (default 0.01)
  hand_over_failure  share of failed hand-overs (default 0.1)
  route_length    metres from the depot to room 2 (default 10)

  marie run examples/quickstart/delivery.plan \
      --world "exec:python3 examples/quickstart/delivery_world.py" --seed 3
  marie experiment examples/quickstart/delivery.plan \
      --world "exec:python3 examples/quickstart/delivery_world.py" --trials 100 \
      --planner marie2001,regress --set route_failure=0.1,0.3,0.5
"""
import json
import random
import sys

DEFAULTS = {"route_failure": 0.3, "person_rate": 0.05, "block_rate": 0.01,
            "hand_over_failure": 0.1, "route_length": 10.0}


def send(message):
    sys.stdout.write(json.dumps(message) + "\n")


def main():
    rng = random.Random(0)
    parameters = dict(DEFAULTS)
    running = {}            # id -> [operation, ends at ms or None, ok, speed]
    route_left = 0.0        # metres of the planned route not yet driven
    person_until = None     # ms when the person in front walks away
    person = False
    now = 0
    for line in sys.stdin:
        request = json.loads(line)
        kind = request["type"]
        out = []
        if kind == "hello":
            # Version 2 of the protocol gives the run's seed and parameters.
            rng = random.Random(request.get("seed", 0))
            for name, value in request.get("parameters", {}).items():
                if name not in DEFAULTS:
                    send({"type": "error", "message": f"delivery_world has no parameter `{name}`"})
                    sys.stdout.flush()
                    return
                parameters[name] = float(value)
            send({"type": "hello", "version": 2, "name": "delivery_world"})
            out.append({"type": "sensor", "flag": "person_ahead", "value": False})
        elif kind == "start":
            now = request["ms"]
            op, args = request["operation"], request["args"]
            if op == "plan_route":
                ok = rng.random() >= parameters["route_failure"]
                if ok:
                    route_left = parameters["route_length"]
                running[request["id"]] = [op, now + 1000, ok, 0]
            elif op == "drive_route":
                running[request["id"]] = [op, None, True, args["speed"]]
            elif op == "wait":
                running[request["id"]] = [op, now + int(args["time"] * 1000), True, 0]
            elif op == "hand_over":
                ok = rng.random() >= parameters["hand_over_failure"]
                running[request["id"]] = [op, now + 1000, ok, 0]
            else:
                out.append({"type": "finished", "id": request["id"], "ok": False})
        elif kind == "abort":
            running.pop(request["id"], None)
        elif kind == "tick":
            step = (request["ms"] - now) / 1000.0
            now = request["ms"]
            driving = [i for i, r in running.items() if r[0] == "drive_route"]
            if person and person_until is not None and now >= person_until:
                person = False
                out.append({"type": "sensor", "flag": "person_ahead", "value": False})
            for i in driving:
                if route_left <= 0:
                    running.pop(i)
                    out.append({"type": "finished", "id": i, "ok": False})  # no route
                    continue
                if not person:
                    route_left -= running[i][3] * step
                if route_left <= 0:
                    running.pop(i)
                    out.append({"type": "finished", "id": i, "ok": True})
                elif not person and rng.random() < parameters["block_rate"] * step:
                    running.pop(i)
                    out.append({"type": "finished", "id": i, "ok": False})  # blocked
                elif not person and rng.random() < parameters["person_rate"] * step:
                    person = True
                    person_until = now + rng.choice((1000, 2000, 3000, 4000))
                    out.append({"type": "sensor", "flag": "person_ahead", "value": True})
            for i, r in list(running.items()):
                if r[1] is not None and now >= r[1]:
                    running.pop(i)
                    out.append({"type": "finished", "id": i, "ok": r[2]})
        for message in out:
            send(message)
        send({"type": "done"})
        sys.stdout.flush()  # the runtime waits for the whole answer
        if kind == "halt":
            break


if __name__ == "__main__":
    main()
