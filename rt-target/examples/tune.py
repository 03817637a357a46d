"""Tune a running teleop-rt over zenoh with the stock client (eclipse-zenoh).

    python rt-target/examples/tune.py --config operator.json5 --rig rig1 set Gp 2
    python rt-target/examples/tune.py --config operator.json5 --rig rig1 fixtures teleop-core/data/walls/paper_cylinder.json
    python rt-target/examples/tune.py --config operator.json5 --rig rig1 disable

`--config` is a zenoh JSON5 client config with the rig's endpoint and this user's credentials
(`transport.auth.usrpwd.user`, `password`); see rt-target/README.md, "Tuning over the network".
Prints the rig's reply (JSON); exits 0 accepted, 1 refused, 2 no reply.
"""

import argparse
import json
import sys
import time

import zenoh


def send(session, rig, verb, payload=b"", user=None, timeout=5.0):
    """One command to teleop/<rig>/cmd/<verb>; the reply as a dict, or None without one."""
    key = f"teleop/{rig}/cmd/{verb}"
    deadline = time.monotonic() + timeout
    while True:
        # The rig's queryable may take a moment to be known after the session opens.
        replies = list(session.get(key, payload=payload, attachment=user, timeout=min(2.0, timeout)))
        for r in replies:
            if r.ok is not None:
                return json.loads(r.ok.payload.to_string())
        if time.monotonic() >= deadline:
            return None
        time.sleep(0.1)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--config", required=True, help="zenoh JSON5 client config (endpoint, credentials)")
    p.add_argument("--rig", default="sim")
    p.add_argument("--timeout", type=float, default=5.0)
    sub = p.add_subparsers(dest="verb", required=True)
    s = sub.add_parser("set")
    s.add_argument("name")
    s.add_argument("value")
    f = sub.add_parser("fixtures")
    f.add_argument("file")
    sub.add_parser("reset")
    sub.add_parser("disable")
    a = p.parse_args(argv)

    if a.verb == "set":
        try:
            value = json.loads(a.value)
        except ValueError:
            value = a.value  # the rig refuses it, and says why
        payload = json.dumps({"name": a.name, "value": value}).encode()
    elif a.verb == "fixtures":
        payload = open(a.file, "rb").read()
    else:
        payload = b""
    config = zenoh.Config.from_file(a.config)
    try:
        user = json.loads(config.get_json("transport/auth/usrpwd/user"))
    except Exception:
        user = None
    with zenoh.open(config) as session:
        reply = send(session, a.rig, a.verb, payload, user, a.timeout)
    if reply is None:
        print(f"no reply from teleop/{a.rig}/cmd/{a.verb}: not reachable, or not allowed", file=sys.stderr)
        return 2
    print(json.dumps(reply))
    return 0 if reply.get("accepted") else 1


if __name__ == "__main__":
    sys.exit(main())
