"""The closed loop of the four FMUs in dist/ (cargo xtask dist) through fmpy, independently of
the Rust runner: the paper's section 7 bounds, agreement with the Rust runner
(teleop-cosim), fmpy.ssp.simulate_ssp on dist/teleop.ssp, and the dask sweep.

The fmpy side is cosim/python/fmpy_cosim.py: FMU2Slave instances wired from
cosim/data/system.json, Jacobi order (all step on the previous communication point's
outputs, then all connections are applied). Missing FMUs fail the tests.
"""

import json
import math
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "cosim" / "python"))
sys.path.insert(0, str(ROOT / "cosim"))
import fmpy_cosim  # noqa: E402
import sweep_dask  # noqa: E402

DIST = ROOT / "dist"
SCENARIOS = ROOT / "cosim" / "data" / "scenarios"
PAPER = [ROOT / "cosim" / "data" / p for p in json.loads((ROOT / "cosim" / "data" / "paper.json").read_text())["scenarios"]]


@pytest.fixture(scope="session", autouse=True)
def fmus():
    need = ["teleop_controller", "master_arm", "chula3", "operator"]
    missing = [n for n in need if not (DIST / f"{n}.fmu").is_file()]
    if missing:
        pytest.fail(f"missing FMUs in dist/: {missing}; build them with `cargo xtask dist`")


def teleop_cosim(*args):
    """Runs the Rust runner through cargo (built by `cargo test --release` or on demand)."""
    cmd = ["cargo", "run", "--release", "-q", "-p", "cosim", "--bin", "teleop-cosim", "--", *map(str, args)]
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    assert r.returncode in (0, 1), f"{cmd} failed:\n{r.stderr}"
    return r


@pytest.mark.parametrize("path", PAPER, ids=[p.stem for p in PAPER])
def test_paper_scenario_meets_the_papers_bounds_through_fmpy(path):
    s = fmpy_cosim.Scenario(path)
    names, rows = fmpy_cosim.run_scenario(s, DIST)
    assert rows.shape[0] == s.steps() + 1
    m = fmpy_cosim.metrics(s, names, rows)
    if s.metrics.get("fixture") is not None:
        # Beyond the paper: the slave held to the region (numpy's distances, not the runner's).
        assert m["fixture_pass"], m
        press = s.metrics["fixture"].get("penetration")
        if press is not None:
            want = press["force"] / press["k1"]
            assert abs(m["master_penetration"] - want) <= 0.1 * want, m
        return
    # Section 7: "the maximum error in translation and orientation are less than 5 mm and 5 degrees".
    assert m["max_pos"] < 0.005, m
    assert m["max_rot"] < math.radians(5.0), m
    # The errors from the plants' true poses, mapped here in numpy, against the controller's
    # own from its encoders: they differ by the encoders' resolution (measured 0.2 mm, 0.09 deg).
    pos, rot = fmpy_cosim.true_errors(s, names, rows)
    # Where a wall holds the target back (x_sd is not the stick's image) the controller's error
    # is against that target: those rows are left out.
    xyz = lambda name: np.stack([fmpy_cosim.column(names, rows, f"controller.{name}[{i}]") for i in (1, 2, 3)], axis=1)
    free = np.all(xyz("x_sd") == xyz("x_mapped"), axis=1)
    assert np.max(np.abs(pos - fmpy_cosim.column(names, rows, "controller.err.pos"))[free]) < 0.5e-3
    assert np.max(np.abs(rot - fmpy_cosim.column(names, rows, "controller.err.rot"))[free]) < math.radians(0.25)
    t = fmpy_cosim.column(names, rows, "time")
    status = fmpy_cosim.column(names, rows, "controller.status").astype(int)
    assert not np.any(status & 1), "no non-finite inputs reached the controller"
    if s.metrics.get("boundary") is not None:
        b = s.metrics["boundary"]
        # The run starts beyond the boundary, the wall brings the stick inside and keeps it there.
        assert m["start_penetration"] >= b["start_outside"], m
        assert m["reached_at"] is not None and m["reached_at"] <= b["reach_within"], m
        assert m["kept"], m
        pen = fmpy_cosim.column(names, rows, "controller.wall.penetration")
        # The wall pushes back while the point is outside: the wall force points inwards.
        x = xyz("x_mapped")
        F = np.stack([fmpy_cosim.column(names, rows, f"controller.wall.F[{i}]") for i in (1, 2, 3)], axis=1)
        c = np.array([s.value("controller", f"wall.center[{i}]") for i in (1, 2, 3)])
        out = pen > 1e-4
        radial = (x - c)[:, :2]
        assert np.all(np.einsum("ij,ij->i", F[out, :2], radial[out]) < 0), "the wall force points to the axis"
        assert t[np.argmax(pen <= b["tolerance"])] == m["reached_at"]
    else:
        assert m["tracking_pass"]


def test_rust_runner_and_fmpy_agree_on_every_signal(tmp_path):
    # Both are Jacobi on the same FMUs with the same initialization: the same numbers.
    path = SCENARIOS / "general_gp2.json"
    csv = tmp_path / "rust.csv"
    teleop_cosim("run", path, "--stop", 2.0, "--out", csv)
    rn, rr = fmpy_cosim.read_csv(csv)
    s = fmpy_cosim.Scenario(path)
    pn, pr = fmpy_cosim.run_scenario(s, DIST, stop=2.0)
    assert rn == pn
    assert rr.shape == pr.shape == (2001, len(pn))
    diff = np.abs(rr - pr)
    worst = int(np.argmax(diff.max(axis=0)))
    assert diff.max() <= 1e-9, f"{pn[worst]} differs by {diff.max()}"
    # The run moved: this is not a comparison of constants.
    assert np.ptp(pr[:, pn.index("controller.x_sd[1]")]) > 0.005


def test_the_ssp_validates_against_the_ssp_1_0_schema_and_names_every_connection():
    # fmpy carries the SSP 1.0 XSDs; read_ssd validates SystemStructure.ssd against them.
    from fmpy.ssp.ssd import read_ssd

    ssd = read_ssd(str(DIST / "teleop.ssp"), validate=True)
    system = json.loads((ROOT / "cosim" / "data" / "system.json").read_text())
    names = sorted(e.name for e in ssd.system.elements)
    assert names == sorted(c["name"] for c in system["components"])
    # Every scalar connection, and one from each of the controller's outputs the system exposes.
    expected = sum(c.get("size", 1) for c in system["connections"]) + len(system["outputs"])
    assert len(ssd.system.connections) == expected
    ends = {(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in ssd.system.connections}
    assert ("operator", "deadman", "controller", "enable") in ends
    assert ("master_arm", "q[6]", "controller", "master.q[6]") in ends


def test_simulate_ssp_runs_and_the_runner_reproduces_it_with_zero_init(tmp_path):
    from fmpy.ssp.simulation import simulate_ssp

    ssp = DIST / "teleop.ssp"
    r = simulate_ssp(str(ssp), stop_time=2, step_size=0.001)
    assert len(r) == 2001 or len(r) == 2000
    # simulate_ssp starts every connector at 0.0: in the first step the controller sees
    # master.q = 0 and slave.theta = 0 and anchors its mapping there. The Rust runner's
    # --init zero does the same; its row k+1 is simulate_ssp's row k (which carries t_k).
    scenario = tmp_path / "defaults.json"
    scenario.write_text(json.dumps({
        "name": "defaults", "title": "every parameter at its default", "system": str(ROOT / "cosim" / "data" / "system.json"),
        "start_time": 0.0, "stop_time": 2.0, "step": 0.001, "parameters": {}, "metrics": {"settle": 0.5},
    }))
    csv = tmp_path / "zero.csv"
    teleop_cosim("run", scenario, "--system", ssp, "--init", "zero", "--out", csv, "--signals",
                 "controller.master.q,controller.slave.theta,chula3.tau,master_arm.tau,operator.hand.F,"
                 "operator.deadman,controller.mode")
    names, rows = fmpy_cosim.read_csv(csv)
    n = min(len(r), len(rows) - 1)
    compared = [name for name in names[1:] if name in r.dtype.names]
    assert "operator.deadman" in compared and "chula3.tau[2]" in compared, compared
    for name in compared:
        ours = rows[1:n + 1, names.index(name)]
        theirs = r[name][:n]
        assert np.max(np.abs(ours - theirs)) <= 1e-9, name
    # The zero start: the first step's inputs are zero (master.q = 0, the stick's R = 0). The
    # operator lets go of a stick that is not a pose (deadman off), so the controller stays
    # disabled until the deadman arrives, then anchors at the master's real pose.
    assert rows[0, names.index("controller.master.q[3]")] == 0.0, "the first step sees d3 = 0"
    assert rows[1, names.index("controller.master.q[3]")] > 0.4, "the second the master's 425 mm"
    mode = rows[1:, names.index("controller.mode")]  # simulate_ssp records only connectors
    assert list(mode[:2]) == [0, 0] and np.all(mode[2:] == 1), mode[:6]
    assert r["operator.deadman"][0] == 0 and np.all(r["operator.deadman"][1:] == 1)
    # No drive is thrown against its limit, as it was before the deadman (> 100 N m).
    assert np.max(np.abs(r["chula3.tau[2]"])) < 100.0
    # With the inputs propagated at initialization (the runner's default) the deadman is on
    # from the start.
    ok = tmp_path / "propagate.csv"
    teleop_cosim("run", scenario, "--system", ssp, "--out", ok, "--signals", "chula3.tau,controller.mode")
    pn, pr = fmpy_cosim.read_csv(ok)
    assert np.max(np.abs(pr[:50, pn.index("chula3.tau[2]")])) < 100.0
    assert np.all(pr[1:, pn.index("controller.mode")] == 1)


@pytest.fixture(scope="module")
def tiny_sweep(tmp_path_factory):
    """A sweep of four short boundary runs and the Rust runner's table of it."""
    tmp = tmp_path_factory.mktemp("sweep")
    tiny = tmp / "tiny.json"
    tiny.write_text(json.dumps({
        "name": "tiny", "base": str(SCENARIOS / "boundary_cylinder.json"), "stop_time": 0.8,
        "vary": [{"name": "controller.Gp", "values": [0.5, 1.0]}, {"name": "controller.wall.K1", "values": [500.0, 2000.0]}],
    }))
    out = tmp / "rust.csv"
    teleop_cosim("sweep", tiny, "--out", out)
    return tiny, [line.split(",") for line in out.read_text().splitlines()]


def test_dask_sweep_matches_the_rust_sweep(tiny_sweep):
    tiny, rust = tiny_sweep
    header, rows, raw = sweep_dask.sweep(tiny, scheduler="processes", fmu_dir=DIST)
    assert len(rows) == 4
    assert all("error" not in m for m in raw), raw
    # A stiffer wall brings the stick in sooner (same G_p).
    reached = {(r[0], r[1]): float(r[header.index("reached_s")]) for r in rows}
    assert reached[("0.5", "2000.0")] < reached[("0.5", "500.0")]
    assert rust[0] == header
    assert rust[1:] == rows, "fmpy + dask and the Rust runner's threads give the same table"


# A dask.distributed LocalCluster of two worker processes, started in a process of its own with
# nothing of this checkout on its path (as a cluster on other machines has it): it prints its
# scheduler's and dashboard's addresses and lives until its stdin closes.
CLUSTER = """
import sys
from dask.distributed import LocalCluster
with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address="127.0.0.1:0",
                  host="127.0.0.1") as c:
    print(c.scheduler_address, c.dashboard_link, flush=True)
    sys.stdin.read()
"""


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    pytest.importorskip("distributed", reason="dask.distributed is pinned in tests/requirements.txt")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    p = subprocess.Popen([sys.executable, "-c", CLUSTER], cwd=tmp_path_factory.mktemp("cluster"), env=env,
                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        line = p.stdout.readline().split()
        assert len(line) == 2, f"the cluster did not start (exit {p.poll()})"
        yield line[0], line[1]
    finally:
        p.stdin.close()
        try:
            p.wait(timeout=30)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def test_dask_sweep_on_a_distributed_cluster_matches_the_rust_sweep(cluster, tiny_sweep, capsys):
    import importlib.util
    import urllib.request

    from dask.distributed import Client

    address, dashboard = cluster
    tiny, rust = tiny_sweep
    with Client(address) as client:
        assert len(client.scheduler_info()["workers"]) == 2
        # The workers cannot import the modules until the sweep uploads them (what failed before).
        assert not any(client.run(lambda: importlib.util.find_spec("fmpy_cosim") is not None).values())
    header, rows, raw = sweep_dask.sweep(tiny, scheduler=address, fmu_dir=DIST)
    assert all("error" not in m for m in raw), raw
    assert rust[0] == header
    assert rust[1:] == rows, "fmpy on the cluster's workers and the Rust runner's threads give the same table"
    log = capsys.readouterr().err
    assert f"dask: {address}, 2 workers, 2 threads; dashboard http://127.0.0.1:" in log, log
    assert "sweep: 4/4 runs" in log, log
    # Both workers ran jobs, and the dashboard the log names answers.
    with Client(address) as client:
        ran = client.run(lambda: sum(1 for _ in __import__("sweep_worker")._systems))
    assert sorted(ran.values()) == [1, 1], ran
    with urllib.request.urlopen(dashboard.replace("/status", "/health"), timeout=10) as r:
        assert r.status == 200


def test_paper_writes_the_selected_signals_as_csv_and_every_output_as_npz(tmp_path):
    # One short scenario through `teleop-cosim paper --full`: the CSV holds the selected
    # signals and the true-pose errors, the .npz every output, both the same numbers.
    scenario = SCENARIOS / "boundary_circle_disc.json"
    listing = tmp_path / "list.json"
    listing.write_text(json.dumps({"scenarios": [str(scenario)]}))
    out = tmp_path / "out"
    r = teleop_cosim("paper", "--list", listing, "--out", out, "--full")
    name = json.loads(scenario.read_text())["name"]
    assert f"{name}" in r.stderr and "wrote" in r.stderr, r.stderr
    names, rows = fmpy_cosim.read_csv(out / f"{name}.csv")
    assert names[0] == "time" and "controller.x_sd[1]" in names and "controller.x_m[3]" in names
    assert "true.err.pos" in names and "master_arm.q[1]" not in names, names
    z = np.load(out / f"{name}.npz")
    assert "master_arm.q[1]" in z.files and len(z.files) > 3 * len(names), len(z.files)
    for i, n in enumerate(names):
        if n in z.files:
            assert np.array_equal(z[n], rows[:, i]), n
    assert len(z["time"]) == rows.shape[0]
