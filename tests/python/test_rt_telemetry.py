"""Telemetry of the real-time binary over zenoh, seen by a stock zenoh client (eclipse-zenoh).

Starts `teleop-rt --duration 5` (the default virtual rig on in-process buses) listening on a
port of this test's own, subscribes on loopback to `teleop/sim/**` and checks the rate of the
`state` key against the configured one (±20 %), sequence continuity per key, and the payloads
(fields present, finite numbers, the state reaching "enabled").

The binary is `<target>/release/teleop-rt` (`<target>` is $CARGO_TARGET_DIR or `target/`), as
`cargo test --workspace --release` leaves it; it is built when missing.
"""

import json
import math
import os
import pathlib
import subprocess
import time

import zenoh

ROOT = pathlib.Path(__file__).resolve().parents[2]
ENDPOINT = "tcp/127.0.0.1:17462"
SETTINGS = json.loads((ROOT / "rt-target/data/teleop.json").read_text())


def binary() -> pathlib.Path:
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    exe = target / "release" / "teleop-rt"
    if not exe.exists():
        subprocess.run(["cargo", "build", "--release", "-p", "rt-target", "--bin", "teleop-rt"], cwd=ROOT, check=True)
    return exe


def test_default_run_publishes_state_at_the_configured_rate():
    # The shared 2-core VM stalls for up to ~100 ms under load; the default overrun limit (20
    # missed cycles) would stop the rig, rightly. This test is about telemetry.
    proc = subprocess.Popen(
        [str(binary()), "--duration", "5", "--listen", ENDPOINT, "--overrun-limit", "1000000", "--quiet"],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(0.3)
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", json.dumps([ENDPOINT]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    by_key = {}
    with zenoh.open(conf) as session:
        sub = session.declare_subscriber("teleop/sim/**")
        deadline = time.monotonic() + 8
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
    assert proc.returncode == 0, out + err
    assert "TELEOP-RT-DONE state=disabled furthest=enabled faults=0" in out, out

    for k in ["master/joint_state", "master/pose", "master/torque", "slave/joint_state", "slave/pose",
              "slave/torque", "wall", "state", "stats"]:
        assert f"teleop/sim/{k}" in by_key, sorted(by_key)

    state = by_key["teleop/sim/state"]
    want = 1000.0 / SETTINGS["telemetry"]["decimation"]
    rate = (len(state) - 1) / (state[-1]["t"] - state[0]["t"])
    assert abs(rate - want) <= 0.2 * want, f"state at {rate:.1f} Hz, configured {want} Hz"

    for key, msgs in by_key.items():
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
