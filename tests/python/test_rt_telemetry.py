"""Telemetry of the real-time binary over zenoh, seen by a stock zenoh client (eclipse-zenoh).

Starts `teleop-rt --duration 5` (the default virtual rig on in-process buses) listening on a
free port (the kernel's pick for port 0; another port if teleop-rt cannot listen there),
subscribes on loopback to `teleop/sim/**` and checks the rate of the `state` key against the
configured one (every decimated cycle published; the wall-clock rate within what the shared
VM's stalls explain; no silence), sequence continuity per key, and the payloads (fields
present, finite numbers, the state reaching "enabled"); every payload received is valid
against the shipped JSON Schema (docs/telemetry/), which the `schema` key publishes.

The binary is `<target>/release/teleop-rt` (`<target>` is $CARGO_TARGET_DIR or `target/`), as
`cargo test --workspace --release` leaves it; it is built when missing.
"""

import json
import math
import os
import pathlib
import socket
import subprocess
import time

import jsonschema
import zenoh

ROOT = pathlib.Path(__file__).resolve().parents[2]
DURATION_S = 5.0
SETTINGS = json.loads((ROOT / "rt-target/data/teleop.json").read_text())
SCHEMA = json.loads((ROOT / "docs/telemetry/teleop-telemetry.schema.json").read_text())


def binary() -> pathlib.Path:
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    exe = target / "release" / "teleop-rt"
    if not exe.exists():
        subprocess.run(["cargo", "build", "--release", "-p", "rt-target", "--bin", "teleop-rt"], cwd=ROOT, check=True)
    return exe


def free_port() -> int:
    """A port free on loopback now (bound at 0, then released for teleop-rt)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def run_and_subscribe(endpoint):
    """teleop-rt on `endpoint` with the shipped settings (the virtual rig's own overrun limit
    rides out the VM's stalls) and a peer subscriber; None if teleop-rt could not listen."""
    proc = subprocess.Popen(
        [str(binary()), "--duration", str(DURATION_S), "--listen", endpoint, "--quiet"],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(0.3)
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    by_key = {}
    with zenoh.open(conf) as session:
        sub = session.declare_subscriber("teleop/sim/**")
        deadline = time.monotonic() + 12
        while time.monotonic() < deadline:
            s = sub.try_recv()
            if s is None:
                if proc.poll() is not None:
                    break
                time.sleep(0.002)
                continue
            by_key.setdefault(str(s.key_expr), []).append(json.loads(s.payload.to_string()))
        # What arrived after the process ended.
        while (s := sub.try_recv()) is not None:
            by_key.setdefault(str(s.key_expr), []).append(json.loads(s.payload.to_string()))
    out, err = proc.communicate(timeout=10)
    if "zenoh session:" in out:
        # This run could not listen there: whatever came in was another process's.
        return None
    assert proc.returncode == 0, out + err
    return out, by_key


def test_default_run_publishes_state_at_the_configured_rate():
    for _ in range(3):
        got = run_and_subscribe(f"tcp/127.0.0.1:{free_port()}")
        if got is not None:
            break
    assert got is not None, "teleop-rt could not listen on any of three free ports"
    out, by_key = got
    assert "TELEOP-RT-DONE state=disabled furthest=enabled faults=0" in out, out

    for k in ["master/joint_state", "master/pose", "master/torque", "slave/joint_state", "slave/pose",
              "slave/torque", "wall", "state", "stats"]:
        assert f"teleop/sim/{k}" in by_key, sorted(by_key)

    state = by_key["teleop/sim/state"]
    decimation = SETTINGS["telemetry"]["decimation"]
    want = 1000.0 / decimation
    t = [m["t"] for m in state]
    cycles = [m["cycle"] for m in state]
    # Every decimated cycle the loop ran is published (this halves if every other one is lost).
    expected = (cycles[-1] - cycles[0]) // decimation + 1
    assert len(state) >= 0.97 * expected, f"{len(state)} state samples for {expected} decimated cycles"
    assert all((b - a) % decimation == 0 for a, b in zip(cycles, cycles[1:]))
    # Wall-clock rate: the configured one less what host stalls cost (about 10 % under load).
    rate = (len(state) - 1) / (t[-1] - t[0])
    assert 0.6 * want <= rate <= 1.1 * want, f"state at {rate:.1f} Hz, configured {want} Hz"
    # It never stopped: from the first second to the last, no silence over 1 s.
    assert t[0] < 1.0 and t[-1] > DURATION_S - 1.0, (t[0], t[-1])
    assert max(b - a for a, b in zip(t, t[1:])) < 1.0

    for key, msgs in by_key.items():
        if key == "teleop/sim/schema":
            continue  # the JSON Schema document itself, no sequence number
        seqs = [m["seq"] for m in msgs]
        assert all(b > a for a, b in zip(seqs, seqs[1:])), key
        gaps = sum(b - a - 1 for a, b in zip(seqs, seqs[1:]))
        assert gaps <= 0.01 * len(seqs), f"{key}: {gaps} gaps in {len(seqs)}"

    names = [m["state"] for m in state]
    assert "enabled" in names, names
    first = names.index("enabled")
    assert set(names[:first]) <= {"disabled", "enabling", "aligned"}, names[:first]
    assert all(m["fault"] is None for m in state)

    def finite(xs):
        return all(isinstance(x, (int, float)) and math.isfinite(x) for x in xs)

    for m in by_key["teleop/sim/master/joint_state"]:
        assert len(m["q"]) == 6 and finite(m["q"]) and finite(m["qd"])
    for m in by_key["teleop/sim/slave/torque"]:
        assert len(m["tau"]) == 6 and finite(m["tau"])
    for m in by_key["teleop/sim/slave/pose"]:
        assert finite(m["x"]) and finite(m["x_des"]) and len(m["R"]) == 9 and finite(m["R"])
    stats = by_key["teleop/sim/stats"][-1]
    assert stats["ring"]["samples_dropped"] == 0
    assert 500 < stats["rate_hz"] < 1500 or stats["window_s"] < 0.5, stats


def test_every_payload_is_valid_against_the_shipped_schema():
    for _ in range(3):
        got = run_and_subscribe(f"tcp/127.0.0.1:{free_port()}")
        if got is not None:
            break
    assert got is not None, "teleop-rt could not listen on any of three free ports"
    _, by_key = got
    jsonschema.Draft202012Validator.check_schema(SCHEMA)
    # The schema key carries the document itself.
    assert by_key["teleop/sim/schema"][0] == SCHEMA
    checked = 0
    for key, msgs in by_key.items():
        suffix = key.split("/", 2)[2]
        if suffix == "schema":
            continue
        assert suffix in SCHEMA["keys"], f"{key} is not in the schema"
        v = jsonschema.Draft202012Validator({"$ref": SCHEMA["keys"][suffix], "$defs": SCHEMA["$defs"]})
        for m in msgs:
            v.validate(m)
            checked += 1
    assert {"teleop/sim/parameters", "teleop/sim/controller_inputs", "teleop/sim/stats"} <= set(by_key)
    assert checked > 4000, checked
    state = by_key["teleop/sim/state"]
    # The wall clock beside the run's clock: now, and advancing with it.
    assert abs(state[-1]["t_wall_ns"] / 1e9 - time.time()) < 60
    dt_wall = (state[-1]["t_wall_ns"] - state[0]["t_wall_ns"]) / 1e9
    assert abs(dt_wall - (state[-1]["t"] - state[0]["t"])) < 0.05
