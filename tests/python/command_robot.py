#!/usr/bin/env python3
"""Commands a robot of the fleet through Zenoh alone, with the `eclipse-zenoh` package and
no code of this project: sends a plain-text utterance to the hub's text interface, prints
the JSON reply, then prints the robots' JSON replies until the final one.

    python3 command_robot.py --connect tcp/127.0.0.1:7447 --fleet default \
        --operator py "husky, drive to the cone"

Exits 0 when the mission succeeded, 1 when it failed, 2 on no answer in time.
"""

import argparse
import json
import queue
import sys
import time

import zenoh


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--connect", required=True, help="a Zenoh endpoint, e.g. tcp/127.0.0.1:7447")
    ap.add_argument("--fleet", default="default")
    ap.add_argument("--operator", default="python")
    ap.add_argument("--robot", default=None, help="address this robot (else: name it first in the text)")
    ap.add_argument("--timeout", type=float, default=60.0, help="seconds to wait for the final word")
    ap.add_argument("text")
    args = ap.parse_args()

    config = zenoh.Config()
    config.insert_json5("mode", '"client"')
    config.insert_json5("connect/endpoints", json.dumps([args.connect]))
    config.insert_json5("scouting/multicast/enabled", "false")
    replies: "queue.Queue[dict]" = queue.Queue()
    with zenoh.open(config) as session:
        base = f"fleet/{args.fleet}/operator/{args.operator}"
        # Subscribe before speaking, so no reply is missed.
        sub = session.declare_subscriber(
            f"{base}/replies", lambda s: replies.put(json.loads(s.payload.to_string()))
        )
        selector = f"{base}/say" + (f"?robot={args.robot}" if args.robot else "")
        answer = None
        for reply in session.get(selector, payload=args.text, timeout=10.0):
            if reply.ok is not None:
                answer = json.loads(reply.ok.payload.to_string())
            else:
                answer = json.loads(reply.err.payload.to_string())
            break
        if answer is None:
            print(json.dumps({"type": "error", "text": "the hub did not answer"}))
            return 2
        print(json.dumps(answer), flush=True)
        if answer.get("type") != "dispatched":
            return 0 if answer.get("type") in ("noted", "question") else 1
        command = answer["command_id"]
        deadline = time.monotonic() + args.timeout
        while time.monotonic() < deadline:
            try:
                event = replies.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                break
            if event.get("command_id") != command:
                continue
            print(json.dumps(event), flush=True)
            if event.get("final"):
                sub.undeclare()
                return 0 if event.get("status") == "succeeded" else 1
        print(json.dumps({"type": "error", "text": "no final word in time"}))
        return 2


if __name__ == "__main__":
    sys.exit(main())
