"""The Python tuning example (rt-target/examples/tune.py, stock eclipse-zenoh) against a running
`teleop-rt` started from the shipped site configuration (zenoh's user/password authentication
and access control) with credentials written into a temp dir: the operator's `set Gp 2` is
accepted with the cycle it took effect in, an out-of-range value is refused with the range,
and a user outside the ACL gets no reply."""

import json
import subprocess
import sys
import time

from test_rt_telemetry import ROOT, binary, free_port

EXAMPLE = ROOT / "rt-target/examples/tune.py"


def client(tmp_path, endpoint, user, password):
    path = tmp_path / f"{user}.json5"
    path.write_text(json.dumps({
        "mode": "client",
        "connect": {"endpoints": [endpoint]},
        "scouting": {"multicast": {"enabled": False}},
        "transport": {"auth": {"usrpwd": {"user": user, "password": password}}},
    }))
    return path


def tune(config, *args, timeout="3"):
    return subprocess.run(
        [sys.executable, str(EXAMPLE), "--config", str(config), "--rig", "rig1", "--timeout", timeout, *args],
        capture_output=True, text=True, timeout=60,
    )


def test_the_python_example_tunes_a_running_rig_as_its_operator_only(tmp_path):
    creds = tmp_path / "credentials.txt"
    creds.write_text("operator:op-secret\nviewer:view-secret\n")
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    site = (ROOT / "rt-target/data/zenoh-site.json5").read_text()
    site = site.replace("/etc/teleop/zenoh-credentials.txt", str(creds)).replace("tcp/0.0.0.0:7447", endpoint)
    (tmp_path / "site.json5").write_text(site)
    with open(tmp_path / "stdout.txt", "w") as out, open(tmp_path / "stderr.txt", "w") as err:
        rig = subprocess.Popen(
            [str(binary()), "--duration", "30", "--rig", "rig1", "--zenoh-config", str(tmp_path / "site.json5")],
            stdin=subprocess.DEVNULL, stdout=out, stderr=err,
        )
    try:
        time.sleep(1.0)
        assert rig.poll() is None, (tmp_path / "stdout.txt").read_text()
        operator = client(tmp_path, endpoint, "operator", "op-secret")
        r = tune(operator, "set", "Gp", "2")
        assert r.returncode == 0, r.stdout + r.stderr
        reply = json.loads(r.stdout)
        assert reply["accepted"] and reply["value"] == 2.0 and isinstance(reply["cycle"], int), reply
        r = tune(operator, "set", "Gp", "1000")
        assert r.returncode == 1 and "outside its range" in json.loads(r.stdout)["why"], r.stdout
        viewer = client(tmp_path, endpoint, "viewer", "view-secret")
        r = tune(viewer, "set", "Gp", "3", timeout="1")
        assert r.returncode == 2, r.stdout + r.stderr
    finally:
        rig.terminate()
        rig.wait(timeout=30)
    assert "audit: user=operator set Gp 1.0 -> 2.0: accepted" in (tmp_path / "stderr.txt").read_text()
