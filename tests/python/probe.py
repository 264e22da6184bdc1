#!/usr/bin/env python3
"""Probes what a Zenoh identity may do at the fleet's router, for the authorisation tests.

    probe.py --connect EP --user U --password P query KEY
        sends garbage to the queryable KEY; prints {"replies": n} (any answer, even an
        error, means the query reached whoever serves KEY)
    probe.py --connect EP --user U --password P put KEY --watch-user W --watch-password Q
        puts on KEY while a second session (W) subscribes to KEY; prints {"received": n}
    probe.py --connect EP --user U --password P serve KEY --watch-user W --watch-password Q
        answers queries on KEY while a second session (W) asks KEY, again until it hears an
        answer or 3 s pass; prints {"replies": n}
Without --user the session tries to log in with no credentials; {"connected": false} then.
"""

import argparse
import json
import sys
import time

import zenoh


def session(connect, user, password):
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([connect]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    if user:
        conf.insert_json5("transport/auth/usrpwd/user", json.dumps(user))
        conf.insert_json5("transport/auth/usrpwd/password", json.dumps(password))
    return zenoh.open(conf)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--connect", required=True)
    ap.add_argument("--user")
    ap.add_argument("--password")
    sub = ap.add_subparsers(dest="what", required=True)
    q = sub.add_parser("query")
    q.add_argument("key")
    p = sub.add_parser("put")
    p.add_argument("key")
    p.add_argument("--watch-user", required=True)
    p.add_argument("--watch-password", required=True)
    v = sub.add_parser("serve")
    v.add_argument("key")
    v.add_argument("--watch-user", required=True)
    v.add_argument("--watch-password", required=True)
    args = ap.parse_args()
    try:
        s = session(args.connect, args.user, args.password)
    except Exception as e:  # the router refused the login
        print(json.dumps({"connected": False, "error": str(e)}))
        return 0
    with s:
        if args.what == "query":
            replies = list(s.get(args.key, payload=b"\xff\xfe garbage", timeout=3.0))
            print(json.dumps({"connected": True, "replies": len(replies)}))
        elif args.what == "serve":
            queryable = s.declare_queryable(args.key, lambda q: q.reply(q.key_expr, b"forged"))
            replies = 0
            with session(args.connect, args.watch_user, args.watch_password) as w:
                deadline = time.monotonic() + 3.0
                while replies == 0 and time.monotonic() < deadline:
                    replies = len(list(w.get(args.key, timeout=0.5)))
            queryable.undeclare()
            print(json.dumps({"connected": True, "replies": replies}))
        else:
            got = []
            with session(args.connect, args.watch_user, args.watch_password) as w:
                w.declare_subscriber(args.key, lambda sample: got.append(str(sample.key_expr)))
                time.sleep(1.0)
                for _ in range(5):
                    s.put(args.key, b"spoofed")
                    time.sleep(0.1)
                time.sleep(1.0)
            print(json.dumps({"connected": True, "received": len(got)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
