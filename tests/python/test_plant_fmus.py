"""The plant FMUs (master_arm, chula3, operator) seen by fmpy: validation, 10 s at 1 ms steps,
and behaviour against physics: the counterbalanced master stays put and moves along a hand
force, the Chula III falls under its payload onto its shoulder stop, the operator's force is
K (x_ref - x) - B v.

The FMUs are built by `cargo xtask dist` into `dist/` (scripts/test.sh runs it first). A
missing FMU fails the tests, it does not skip them.
"""

import math

import numpy as np
import pytest
from fmpy import extract, simulate_fmu
from fmpy.validation import validate_fmu

from conftest import ROOT, Harness

NAMES = ["master_arm", "chula3", "operator"]


def dist_fmu(name):
    path = ROOT / "dist" / f"{name}.fmu"
    if not path.is_file():
        pytest.fail(f"{path} is missing: build it with `cargo xtask dist`")
    return path


@pytest.fixture(scope="module")
def harnesses(tmp_path_factory):
    out = {}
    for name in NAMES:
        path = dist_fmu(name)
        out[name] = Harness(path, extract(str(path), unzipdir=str(tmp_path_factory.mktemp(name))))
    return out


def array(fmu, h, name, n):
    return np.array(fmu.getReal([h.vr[f"{name}[{i}]"] for i in range(1, n + 1)]))


def set_array(fmu, h, name, values):
    fmu.setReal([h.vr[f"{name}[{i}]"] for i in range(1, len(values) + 1)], list(values))


def run(fmu, steps, h=1e-3, t0=0.0):
    for k in range(steps):
        fmu.doStep(t0 + k * h, h)
    return t0 + steps * h


@pytest.mark.parametrize("name", NAMES)
def test_the_fmu_validates(name):
    assert validate_fmu(str(dist_fmu(name))) == []


@pytest.mark.parametrize("name", NAMES)
def test_ten_seconds_at_1ms_steps(name):
    result = simulate_fmu(str(dist_fmu(name)), stop_time=10.0, output_interval=1e-3)
    assert result["time"][-1] == pytest.approx(10.0)
    assert len(result) == 10001
    for field in result.dtype.names:
        assert np.all(np.isfinite(result[field])), field


def test_contract_variables_are_there(harnesses):
    want = {
        "master_arm": ["tau[6]", "hand.F[3]", "hand.M[3]", "q0[6]", "rig", "q[6]", "qd[6]", "x[3]", "v[3]", "R[9]",
                       "w[3]"],
        "chula3": ["tau[6]", "payload", "rig", "theta0[6]", "theta[6]", "thetad[6]", "x[3]", "R[9]"],
        "operator": ["x[3]", "v[3]", "R[9]", "w[3]", "task", "amplitude", "period", "K", "B", "hand.F[3]",
                     "hand.M[3]", "x_ref[3]"],
    }
    for name, names in want.items():
        assert all(n in harnesses[name].vr for n in names), name
    deps = {u.variable.name: sorted(d.name for d in u.dependencies) for u in harnesses["operator"].md.outputs}
    assert deps["hand.F[1]"] == ["v[1]", "v[2]", "v[3]", "x[1]", "x[2]", "x[3]"]
    assert deps["hand.M[2]"] == sorted(["R[%d]" % i for i in range(1, 10)] + ["w[1]", "w[2]", "w[3]"])
    assert deps["x_ref[1]"] == []


def test_master_stays_put_under_zero_inputs(harnesses):
    h = harnesses["master_arm"]
    # Fully balanced (the shipped counterweights balance 0.9 of the arm's weight).
    fmu = h.ready("still", counterbalance=1.0)
    q0 = array(fmu, h, "q", 6)
    x0 = array(fmu, h, "x", 3)
    run(fmu, 2000)
    assert np.max(np.abs(array(fmu, h, "q", 6) - q0)) == 0.0  # not one encoder count
    assert np.linalg.norm(array(fmu, h, "x", 3) - x0) < 1e-9
    fmu.terminate()
    fmu.freeInstance()


@pytest.mark.parametrize("force", [[0.0, 0.0, 2.0], [-2.0, 0.0, 0.0], [0.0, 1.5, -1.0]])
def test_master_moves_along_a_constant_hand_force(harnesses, force):
    h = harnesses["master_arm"]
    fmu = h.ready("pushed")
    x0 = array(fmu, h, "x", 3)
    set_array(fmu, h, "hand.F", force)
    run(fmu, 200)
    dx = array(fmu, h, "x", 3) - x0
    f = np.array(force)
    # From rest, dx ~ 0.5 t^2 Lambda^-1 F with the stick's positive-definite inverse inertia.
    assert np.linalg.norm(dx) > 1e-3
    assert dx @ f / (np.linalg.norm(dx) * np.linalg.norm(f)) > 0.5
    fmu.freeInstance()


def test_chula3_falls_under_its_payload_onto_the_shoulder_stop(harnesses):
    h = harnesses["chula3"]
    fmu = h.ready("falling")
    z0 = array(fmu, h, "x", 3)[2]
    run(fmu, 5000)
    q = array(fmu, h, "q", 6)
    joint2_max = 1.0471975511965976  # teleop-core/data/chula3.json joint_max[2]
    assert array(fmu, h, "x", 3)[2] < z0 - 0.1
    assert fmu.getInteger([h.vr["limits"]])[0] & 0b10
    assert 0.0 < q[1] - joint2_max < 0.01
    assert abs(array(fmu, h, "thetad", 6)[1]) < 1e-3
    fmu.freeInstance()


def test_chula3_falls_onto_a_table_and_rests_where_k_delta_carries_it(harnesses):
    """A table (env[1], a plane, friction 1) 20 mm under the tool, the arm unpowered: it lands and
    comes to rest on it, the table's force F = k delta at the tool's depth, and the ideal wrist sensor
    reads that force plus the payload's weight, in the tool frame."""
    h = harnesses["chula3"]
    fmu = h.slave("table")
    z0 = 0.182
    k = 1e4
    fmu.setInteger([h.vr["env[1].shape"]], [1])
    set_array(fmu, h, "env[1].center", [0.0, 0.0, z0 - 0.02])
    set_array(fmu, h, "env[1].axis", [0.0, 0.0, 1.0])
    # Friction enough to hold the leaning arm (it would slide off a frictionless table).
    fmu.setReal(
        [h.vr["env[1].stiffness"], h.vr["env[1].damping"], h.vr["env[1].friction"]], [k, 2 * math.sqrt(k * 5.0), 1.0]
    )
    fmu.setBoolean([h.vr["ft.ideal"]], [True])
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    assert not fmu.getBoolean([h.vr["contact.active"]])[0]
    run(fmu, 5000)
    assert fmu.getBoolean([h.vr["contact.active"]])[0]
    x = array(fmu, h, "x", 3)
    f = array(fmu, h, "contact.F", 3)
    depth = (z0 - 0.02) - x[2]
    assert depth > 0.0
    assert f[2] == pytest.approx(k * depth, rel=1e-3, abs=1e-3)
    # At rest but for the smoothed friction's creep (below 1 mm/s it is viscous).
    assert abs(array(fmu, h, "thetad", 6)).max() < 5e-3
    r = array(fmu, h, "R", 9).reshape(3, 3)
    payload = fmu.getReal([h.vr["payload"]])[0]
    sensed = r @ array(fmu, h, "ft.F", 3) - np.array([0.0, 0.0, -9.81 * payload])
    assert np.linalg.norm(sensed - f) < 0.05, (sensed, f)
    fmu.freeInstance()


def test_operator_force_is_the_spring_damper_formula(harnesses):
    h = harnesses["operator"]
    fmu = h.ready("hand", K=400.0, B=5.0, K_rot=2.0, B_rot=0.1)
    t = run(fmu, 1200)
    x, v, w = [0.41, 0.03, 0.01], [0.05, -0.1, 0.2], [0.3, -0.2, 0.1]
    set_array(fmu, h, "x", x)
    set_array(fmu, h, "v", v)
    set_array(fmu, h, "w", w)
    run(fmu, 1, t0=t)
    x_ref = array(fmu, h, "x_ref", 3)
    assert np.array_equal(array(fmu, h, "hand.F", 3), 400.0 * (x_ref - np.array(x)) - 5.0 * np.array(v))
    # The moment: R stays at the home orientation, R_ref has turned; the spring's moment
    # turns R onto R_ref: its rotation vector (M + B_rot w) / K_rot, by Rodrigues.
    r = array(fmu, h, "R", 9).reshape(3, 3)
    r_ref = array(fmu, h, "R_ref", 9).reshape(3, 3)
    phi = (array(fmu, h, "hand.M", 3) + 0.1 * np.array(w)) / 2.0
    angle = np.linalg.norm(phi)
    k = np.array([[0, -phi[2], phi[1]], [phi[2], 0, -phi[0]], [-phi[1], phi[0], 0]]) / angle
    turn = np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k
    assert angle > 1e-3
    assert np.max(np.abs(turn @ r - r_ref)) < 1e-12
    fmu.freeInstance()


def test_operator_force_follows_the_stick_without_a_step(harnesses):
    """hand.F declares a direct dependency on x and v: between steps, a new stick state set
    by the importer shows in hand.F at once (the reference stays where the last step left it),
    as an importer iterating on an algebraic loop needs."""
    h = harnesses["operator"]
    fmu = h.ready("feedthrough", K=400.0, B=5.0)
    t = run(fmu, 500)
    x_ref = array(fmu, h, "x_ref", 3)
    for x, v in [([0.41, 0.03, 0.01], [0.05, -0.1, 0.2]), ([0.43, 0.0, -0.02], [0.0, 0.0, 0.0])]:
        set_array(fmu, h, "x", x)
        set_array(fmu, h, "v", v)
        assert np.array_equal(array(fmu, h, "x_ref", 3), x_ref)
        assert np.array_equal(array(fmu, h, "hand.F", 3), 400.0 * (x_ref - np.array(x)) - 5.0 * np.array(v))
    run(fmu, 1, t0=t)
    fmu.freeInstance()
