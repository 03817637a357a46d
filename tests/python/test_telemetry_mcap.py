"""MCAP recordings of the real-time binary, read back by an independent reader (the `mcap`
package) and checked against the shipped JSON Schema with `jsonschema`.

One 60 s run of the virtual rig (`teleop-rt --duration 60 --record`), with a network recorder
(`teleop-rt record --connect`) killed with SIGKILL half-way through it:

- the rig's own recording: finished (summary, chunk index), zstd chunks, every cycle's
  sample on every sample channel (MCAP sequence and payload `cycle` consecutive, none
  missing), channel schemas valid JSON Schemas equal to the shipped document's, payloads valid
  against them, Foxglove channels present, and no sample dropped by the ring;
- the killed recorder's file: no summary, yet readable from the start up to its last flushed
  chunk;
- the rig's recording replayed through dist/teleop_controller.fmu (`teleop-cosim replay`):
  every output of every cycle the same bits; and a copy with one output changed by one ulp
  at one cycle: the replay names that cycle and signal.

The binary is `<target>/release/teleop-rt` (built when missing), as in test_rt_telemetry.py.
"""

import json
import math
import os
import pathlib
import signal
import socket
import subprocess
import time

import jsonschema
import pytest
from mcap.reader import NonSeekingReader, make_reader
from mcap.writer import Writer

ROOT = pathlib.Path(__file__).resolve().parents[2]
TARGET = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
SCHEMA = json.loads((ROOT / "docs/telemetry/teleop-telemetry.schema.json").read_text())
DURATION_S = 60.0
KILL_AFTER_S = 30.0
SAMPLE_KEYS = ["master/joint_state", "master/pose", "master/torque", "slave/joint_state", "slave/pose",
               "slave/torque", "wall", "state", "controller", "controller_inputs"]
FOXGLOVE = {"master/tf": "foxglove.FrameTransforms", "slave/tf": "foxglove.FrameTransforms",
            "master/pose_in_frame": "foxglove.PoseInFrame", "slave/pose_in_frame": "foxglove.PoseInFrame"}


def cosim(*args):
    """`teleop-cosim` (release, built when missing) with `args`."""
    exe = TARGET / "release" / "teleop-cosim"
    if not exe.exists():
        subprocess.run(["cargo", "build", "--release", "-p", "cosim", "--bin", "teleop-cosim"], cwd=ROOT, check=True)
    if not (ROOT / "dist/teleop_controller.fmu").exists():
        pytest.fail("no dist/teleop_controller.fmu: build it with `cargo xtask dist`")
    return subprocess.run([str(exe), "--fmu-dir", str(ROOT / "dist"), *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=600)


def binary() -> pathlib.Path:
    exe = TARGET / "release" / "teleop-rt"
    if not exe.exists():
        subprocess.run(["cargo", "build", "--release", "-p", "rt-target", "--bin", "teleop-rt"], cwd=ROOT, check=True)
    return exe


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def validator(suffix: str) -> jsonschema.Draft202012Validator:
    """The shipped document's definition of `suffix`, resolved within the document."""
    ref = SCHEMA["keys"][suffix]
    return jsonschema.Draft202012Validator({"$ref": ref, "$defs": SCHEMA["$defs"]})


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """The 60 s run: the rig's recording, the killed recorder's file, the rig's stdout."""
    out_dir = tmp_path_factory.mktemp("mcap")
    rig_file, net_file = out_dir / "rig.mcap", out_dir / "network.mcap"
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    rig = subprocess.Popen(
        [str(binary()), "--duration", str(DURATION_S), "--listen", endpoint, "--quiet", "--record", str(rig_file)],
        stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(0.3)
    net = subprocess.Popen([str(binary()), "record", "--connect", endpoint, str(net_file)],
                           stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(KILL_AFTER_S)
    net.send_signal(signal.SIGKILL)
    net.wait(timeout=10)
    out, err = rig.communicate(timeout=DURATION_S + 30)
    assert rig.returncode == 0, out + err
    assert "zenoh session:" not in out, out
    return rig_file, net_file, out


def read_all(path):
    """The summary and every message as (topic, schema, MCAP sequence, raw JSON)."""
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        messages = [(ch.topic, sch, m.sequence, m.data) for sch, ch, m in reader.iter_messages(log_time_order=False)]
    return summary, messages


def test_the_rigs_recording_has_every_cycle_valid_against_the_schema(recorded):
    rig_file, _, out = recorded
    summary, messages = read_all(rig_file)
    assert summary is not None and summary.chunk_indexes, "finished file: summary and chunk index"
    assert all(c.compression == "zstd" for c in summary.chunk_indexes)
    assert len(summary.chunk_indexes) > 10, "chunked, flushed as it went"

    by_topic = {}
    schemas = {}
    for topic, sch, seq, data in messages:
        by_topic.setdefault(topic, []).append((seq, data))
        schemas[topic] = sch
    first = json.loads(by_topic["teleop/sim/state"][0][1])["cycle"]
    for k in SAMPLE_KEYS:
        msgs = by_topic[f"teleop/sim/{k}"]
        seqs = [s for s, _ in msgs]
        # Every cycle, none lost: MCAP sequences consecutive, and each payload's seq and cycle
        # its place (all of them for the state and the controller's inputs, a sample else).
        assert seqs == list(range(len(seqs))), k
        assert len(msgs) >= 0.99 * DURATION_S * 1000, f"{k}: {len(msgs)} cycles recorded"
        step = 1 if k in ("state", "controller_inputs") else 97
        for seq, data in msgs[::step]:
            v = json.loads(data)
            assert v["seq"] == seq and v["cycle"] == first + seq, (k, seq, v["seq"], v["cycle"])
    wall = [json.loads(d)["t_wall_ns"] for _, d in by_topic["teleop/sim/state"]]
    assert all(b >= a for a, b in zip(wall, wall[1:])), "the wall clock goes back"
    assert abs(wall[-1] / 1e9 - time.time()) < 120, "ns since the Unix epoch, now"

    # Channel schemas: valid JSON Schemas, the shipped document's definitions inlined.
    for k in SAMPLE_KEYS + ["stats", "parameters"]:
        sch = schemas[f"teleop/sim/{k}"]
        assert sch.encoding == "jsonschema"
        body = json.loads(sch.data)
        jsonschema.Draft202012Validator.check_schema(body)
        assert sorted(body["properties"]) == sorted(SCHEMA["$defs"][SCHEMA["keys"][k].split("/")[-1]]["properties"])
    # Payloads valid against the shipped document (every 97th of the 1 kHz channels, all else)
    # and against their own channel's schema.
    checked = 0
    for topic, msgs in by_topic.items():
        suffix = topic.split("/", 2)[2]
        if suffix not in SCHEMA["keys"]:
            continue
        shipped = validator(suffix)
        own = jsonschema.Draft202012Validator(json.loads(schemas[topic].data))
        step = 97 if suffix in SAMPLE_KEYS else 1
        for _, data in msgs[::step]:
            v = json.loads(data)
            shipped.validate(v)
            own.validate(v)
            checked += 1
    assert checked > 5000

    # Foxglove's channels, one message per joint state or pose.
    for t, name in FOXGLOVE.items():
        topic = f"teleop/sim/{t}"
        assert schemas[topic].name == name and schemas[topic].encoding == "jsonschema"
        assert len(by_topic[topic]) == len(by_topic["teleop/sim/master/joint_state"])
    tf = json.loads(by_topic["teleop/sim/slave/tf"][-1][1])["transforms"]
    assert [t["child_frame_id"] for t in tf] == ["slave/base_link"] + [f"slave/link{i}" for i in range(1, 7)] + ["slave/tool"]

    # Parameters at the start, for a replay; kept up with at 1 kHz: no sample dropped.
    params = json.loads(by_topic["teleop/sim/parameters"][0][1])
    assert params["fmu"]["Ts"] == 0.001 and params["rate_hz"] == 1000.0
    stats = json.loads(by_topic["teleop/sim/stats"][-1][1])
    assert stats["ring"]["samples_dropped"] == 0, stats
    assert stats["recorded"] > 0
    assert "ring drops: 0 samples" in out, out


def test_a_recorder_killed_mid_run_leaves_a_file_readable_to_its_last_chunk(recorded):
    _, net_file, _ = recorded
    with open(net_file, "rb") as f:
        # No footer or summary: a seeking reader cannot open it...
        with pytest.raises(Exception):
            make_reader(f).get_summary()
    # ...a streaming one reads every complete chunk in file order, then meets the cut.
    got = []
    with open(net_file, "rb") as f:
        try:
            for record in NonSeekingReader(f, validate_crcs=True).iter_messages(log_time_order=False):
                got.append(record)
        except Exception as cut:  # the unfinished chunk at the end
            print(f"stopped at the cut: {cut!r}")
    state = [json.loads(m.data) for _, ch, m in got if ch.topic == "teleop/sim/state"]
    # Published at 100 Hz for the ~30 s the recorder ran, less the last flush period (0.5 s)
    # and its start-up.
    assert len(state) > 0.8 * (KILL_AFTER_S - 2) * 100, len(state)
    seqs = [m["seq"] for m in state]
    assert all(b > a for a, b in zip(seqs, seqs[1:]))
    for m in state[::50]:
        validator("state").validate(m)
    topics = {ch.topic for _, ch, _ in got}
    assert "teleop/sim/master/tf" in topics and "teleop/sim/stats" in topics, topics


def test_the_replay_through_the_fmu_reproduces_every_output_bit_for_bit(recorded):
    rig_file, _, _ = recorded
    r = cosim("replay", str(rig_file))
    assert r.returncode == 0, r.stdout + r.stderr
    line = next(x for x in r.stdout.splitlines() if x.startswith("REPLAY "))
    fields = dict(kv.split("=") for kv in line.split()[1:])
    assert int(fields["cycles"]) >= 0.99 * DURATION_S * 1000, line
    assert int(fields["differing"]) == 0, r.stdout
    assert int(fields["compared"]) >= 90 * int(fields["cycles"]), "every output of the contract"


def test_the_replay_names_the_first_divergence(recorded, tmp_path):
    rig_file, _, _ = recorded
    changed = tmp_path / "changed.mcap"
    cycle, signal = 1234, ("slave.tau", 2)
    with open(rig_file, "rb") as f, open(changed, "wb") as out:
        w = Writer(out)
        w.start()
        channels = {}
        for sch, ch, m in make_reader(f).iter_messages(topics=[
                "teleop/sim/parameters", "teleop/sim/controller", "teleop/sim/controller_inputs"], log_time_order=False):
            if ch.topic not in channels:
                sid = w.register_schema(sch.name, sch.encoding, sch.data)
                channels[ch.topic] = w.register_channel(ch.topic, ch.message_encoding, sid)
            data = m.data
            if ch.topic == "teleop/sim/controller" and json.loads(data)["cycle"] == cycle:
                v = json.loads(data)
                x = v[signal[0]][signal[1]]
                v[signal[0]][signal[1]] = math.nextafter(x, math.inf)
                data = json.dumps(v).encode()
            w.add_message(channels[ch.topic], m.log_time, data, m.publish_time, m.sequence)
        w.finish()
    r = cosim("replay", str(changed))
    assert r.returncode == 1, r.stdout + r.stderr
    assert f"first divergence: cycle {cycle}, slave.tau[3]:" in r.stdout, r.stdout
    assert "REPLAY" in r.stdout and "differing=1\n" in r.stdout + "\n", r.stdout


def test_a_co_simulation_writes_the_same_channels_next_to_its_csv(tmp_path):
    r = cosim("run", "cosim/data/scenarios/general_gp1.json", "--stop", "1", "--mcap", "--out", str(tmp_path / "g.csv"))
    assert r.returncode == 0, r.stdout + r.stderr
    rows = len((tmp_path / "g.csv").read_text().splitlines()) - 1
    summary, messages = read_all(tmp_path / "g.mcap")
    counts = {summary.channels[i].topic: n for i, n in summary.statistics.channel_message_counts.items()}
    for k in ["master/joint_state", "slave/pose", "wall", "controller"] + list(FOXGLOVE):
        assert counts[f"teleop/cosim/{k}"] == rows, k
    for topic, _, _, data in messages[::23]:
        suffix = topic.split("/", 2)[2]
        if suffix in SCHEMA["keys"]:
            validator(suffix).validate(json.loads(data))
