"""The controller FMU `dist/teleop_controller.fmu` seen by fmpy: the interface contract of
docs/interface.md, the life cycle, the response against teleop-core's own tick (the reference
program `fmu-controller/examples/reference_ticks.rs`, bit-exact), the sampling semantics,
G_p changes, walls, FMU state, several instances and threads, and misuse.

The FMU is built by `cargo xtask dist`; a missing FMU fails the tests, it does not skip them.
"""

import json
import math
import os
import subprocess
import threading
from fractions import Fraction

import pytest
from conftest import ROOT, Harness
from fmpy import extract
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Discard, fmi2Error, fmi2LastSuccessfulTime
from fmpy.validation import validate_fmu
from test_export_layer import refused

FMU_PATH = ROOT / "dist" / "teleop_controller.fmu"
TARGET = os.environ.get("CARGO_TARGET_DIR", str(ROOT / "target"))
PAPER_CYLINDER = ROOT / "teleop-core" / "data" / "walls" / "paper_cylinder.json"
TS = 0.001


# --- the interface contract (docs/interface.md, `teleop_controller`), typed from the table ---

def _contract():
    """name -> (causality, type, unit or None, start or None)."""
    rows = {}

    def add(name, causality, type_, unit=None, start=None, n=None):
        if n is None:
            rows[name] = (causality, type_, unit, start)
            return
        for i in range(n):
            u = unit[i] if isinstance(unit, list) else unit
            s = start[i] if isinstance(start, list) else start
            rows[f"{name}[{i + 1}]"] = (causality, type_, u, s)

    joint_units = ["rad", "rad", "m", "rad", "rad", "rad"]
    add("master.q", "input", "Real", joint_units, n=6)
    add("master.qd", "input", "Real", ["rad/s", "rad/s", "m/s", "rad/s", "rad/s", "rad/s"], n=6)
    add("slave.theta", "input", "Real", "rad", n=6)
    add("slave.thetad", "input", "Real", "rad/s", n=6)
    add("enable", "input", "Boolean", start="true")
    add("clutch", "input", "Boolean", start="false")
    add("Gp", "parameter", "Real", start="1.0")
    add("orientation_mode", "parameter", "Enumeration")
    add("wall.shape", "parameter", "Enumeration")
    add("wall.center", "parameter", "Real", "m", n=3)
    add("wall.axis", "parameter", "Real", None, ["0.0", "0.0", "1.0"], n=3)
    add("wall.radius", "parameter", "Real", "m")
    add("wall.K1", "parameter", "Real", "N/m")
    add("wall.K2", "parameter", "Real", "N.s/m")
    add("Ts", "parameter", "Real", "s", "0.001")
    add("master.tau", "output", "Real", ["N.m", "N.m", "N", "N.m", "N.m", "N.m"], n=6)
    add("slave.tau", "output", "Real", "N.m", n=6)
    add("slave.theta_des", "output", "Real", "rad", n=6)
    add("x_sd", "output", "Real", "m", n=3)
    add("x_m", "output", "Real", "m", n=3)
    add("x_s", "output", "Real", "m", n=3)
    add("err.pos", "output", "Real", "m")
    add("err.rot", "output", "Real", "rad")
    add("wall.F", "output", "Real", "N", n=3)
    add("wall.contact", "output", "Boolean")
    add("status", "output", "Integer")
    add("mapping.frame_m", "parameter", "Real", None,
        ["-1.0", "0.0", "0.0", "0.0", "1.0", "0.0", "0.0", "0.0", "-1.0"], n=9)
    add("mapping.frame_s", "parameter", "Real", None,
        ["0.0", "0.0", "1.0", "0.0", "-1.0", "0.0", "1.0", "0.0", "0.0"], n=9)
    return rows


CONTRACT = _contract()
MASTER_JOINT_ARRAYS = ("master.q[", "master.qd[", "master.tau[")


# --- the FMU's inputs and outputs in the reference program's layout ---

INPUTS = {"master_q": "master.q", "master_qd": "master.qd", "slave_theta": "slave.theta",
          "slave_thetad": "slave.thetad"}
REAL_OUTPUTS = {"master_tau": ("master.tau", 6), "slave_tau": ("slave.tau", 6),
                "slave_theta_des": ("slave.theta_des", 6), "slave_q_des": ("slave.q_des", 6),
                "x_sd": ("x_sd", 3), "r_sd": ("R_sd", 9), "x_m": ("x_m", 3), "r_m": ("R_m", 9),
                "x_s": ("x_s", 3), "r_s": ("R_s", 9), "err_pos": ("err.pos", None),
                "err_rot": ("err.rot", None), "wall_f": ("wall.F", 3),
                "wall_penetration": ("wall.penetration", None), "wall_energy": ("wall.energy", None),
                "euler_m": ("euler_m", 3),
                "euler_sd": ("euler_sd", 3), "euler_s": ("euler_s", 3)}
# FMU parameters a script line may change, with the reference program's names.
LINE_PARAMETERS = {"gp": "Gp"}


class Io:
    """Value references of the inputs and outputs, in one fixed order."""

    def __init__(self, vr):
        self.vr = vr
        self.inputs = [vr[f"{name}[{i}]"] for name in INPUTS.values() for i in range(1, 7)]
        self.switches = [vr["enable"], vr["clutch"]]
        self.reals = []
        self.layout = []
        for key, (name, n) in REAL_OUTPUTS.items():
            names = [name] if n is None else [f"{name}[{i}]" for i in range(1, n + 1)]
            self.layout.append((key, len(self.reals), n))
            self.reals += [vr[x] for x in names]

    def set_inputs(self, fmu, line):
        fmu.setReal(self.inputs, [v for key in INPUTS for v in line[key]])
        fmu.setBoolean(self.switches, [line["enable"], line["clutch"]])
        for key, name in LINE_PARAMETERS.items():
            if key in line:
                fmu.setReal([self.vr[name]], [line[key]])

    def outputs(self, fmu):
        values = fmu.getReal(self.reals)
        out = {}
        for key, at, n in self.layout:
            out[key] = values[at] if n is None else values[at:at + n]
        (out["wall_contact"],) = fmu.getBoolean([self.vr["wall.contact"]])
        out["mode"], out["status"] = fmu.getInteger([self.vr["mode"], self.vr["status"]])
        return out

    def ticks(self, fmu):
        return fmu.getInteger([self.vr["ticks"]])[0]


def drive(fmu, io, lines, start=0.0, h=TS):
    """One step of size h per line (inputs set before the step); the outputs after each."""
    out = []
    for n, line in enumerate(lines):
        io.set_inputs(fmu, line)
        fmu.doStep(start + n * h, h)
        out.append(io.outputs(fmu))
    return out


def same(actual, expected):
    """Asserts two runs are equal output by output, bit for bit; names the first difference."""
    assert len(actual) == len(expected)
    for k, (a, e) in enumerate(zip(actual, expected)):
        e = {key: v for key, v in e.items() if key != "near"}  # the FMU reports it in `status`
        if a != e:
            diff = {key: (a[key], e[key]) for key in e if a[key] != e[key]}
            pytest.fail(f"tick {k}: FMU != teleop-core: {diff}")


# --- scripted inputs ---

def q12(x):
    """Inputs on a 1e-12 grid: short decimals, which serde_json reads exactly (its default
    float parsing rounds correctly only for up to ~15 significant digits), so the reference
    program and the FMU see the same bits."""
    return round(x, 12)


def script(harness, n, enable_at=30, clutch=(200, 260), master=None, slave_offset=0.01):
    """n ticks of inputs: the master moving on all joints (or `master(k) -> (q, qd)`), the
    slave off its target and moving, enable false before `enable_at`, the clutch pressed over
    `clutch`."""
    start = {v.name: float(v.start) for v in harness.md.modelVariables if v.start is not None
             and v.type == "Real"}
    q0 = [start[f"master.q[{i}]"] for i in range(1, 7)]
    th0 = [start[f"slave.theta[{i}]"] for i in range(1, 7)]
    amp = [0.02, 0.02, 0.01, 0.1, 0.1, 0.1]  # rad, rad, m, rad, rad, rad
    w = 2 * math.pi * 2.0
    lines = []
    for k in range(n):
        t = k * TS
        if master is None:
            q = [q0[i] + amp[i] * math.sin(w * t + i) - amp[i] * math.sin(i) for i in range(6)]
            qd = [amp[i] * w * math.cos(w * t + i) for i in range(6)]
        else:
            q, qd = master(k, q0)
        th = [th0[i] + slave_offset * (1 + math.sin(3 * t + i)) for i in range(6)]
        thd = [slave_offset * 3 * math.cos(3 * t + i) for i in range(6)]
        lines.append({
            "master_q": [q12(x) for x in q], "master_qd": [q12(x) for x in qd],
            "slave_theta": [q12(x) for x in th], "slave_thetad": [q12(x) for x in thd],
            "enable": k >= enable_at, "clutch": clutch[0] <= k < clutch[1],
        })
    return lines


def ramp(joint, total, ticks, hold):
    """A master moving joint `joint` by `total` over `ticks` ticks at constant rate, then
    holding still for `hold` ticks."""
    def master(k, q0):
        q, qd = list(q0), [0.0] * 6
        if k < ticks:
            q[joint] += total * k / ticks
            qd[joint] = total / (ticks * TS)
        elif k < ticks + hold:
            q[joint] += total
        return q, qd
    return master


# --- fixtures ---

@pytest.fixture(scope="module")
def ctl(tmp_path_factory):
    if not FMU_PATH.is_file():
        pytest.fail(f"{FMU_PATH} is missing: build it with `cargo xtask dist`")
    unzipdir = extract(str(FMU_PATH), unzipdir=str(tmp_path_factory.mktemp("teleop_controller")))
    return Harness(FMU_PATH, unzipdir)


@pytest.fixture(scope="module")
def io(ctl):
    return Io(ctl.vr)


@pytest.fixture(scope="module")
def reference():
    """Runs teleop-core's `Controller::from_defaults()` on script lines (the reference program,
    built here so that it is the current code)."""
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "fmu-controller", "--example",
                    "reference_ticks"], cwd=ROOT, check=True)
    binary = os.path.join(TARGET, "release", "examples", "reference_ticks")

    def run(lines, **first):
        lines = [dict(lines[0], **first)] + lines[1:]
        text = "".join(json.dumps(line) + "\n" for line in lines)
        done = subprocess.run([binary], input=text, capture_output=True, text=True, check=False)
        assert done.returncode == 0, done.stderr
        return [json.loads(x) for x in done.stdout.splitlines()]

    return run


def ready(ctl, name, start=0.0, reals=None, integers=None):
    """An instance with parameters set by name, set up and initialized."""
    fmu = ctl.slave(name)
    for k, v in (reals or {}).items():
        fmu.setReal([ctl.vr[k]], [v])
    for k, v in (integers or {}).items():
        fmu.setInteger([ctl.vr[k]], [v])
    fmu.setupExperiment(startTime=start)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    return fmu


# --- the model description ---

def test_the_fmu_validates():
    assert FMU_PATH.is_file(), f"{FMU_PATH} is missing: build it with `cargo xtask dist`"
    assert validate_fmu(str(FMU_PATH)) == []


def test_every_contract_variable_exists_with_its_causality_type_and_start(ctl):
    md = ctl.md
    assert md.fmiVersion == "2.0" and md.variableNamingConvention == "structured"
    assert md.coSimulation.modelIdentifier == "teleop_controller"
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    byname = {v.name: v for v in md.modelVariables}
    missing = sorted(set(CONTRACT) - set(byname))
    assert not missing, f"contract variables missing: {missing}"
    for name, (causality, type_, unit, start) in CONTRACT.items():
        v = byname[name]
        assert (v.causality, v.type) == (causality, type_), name
        if start is not None:
            assert v.start == start, name
        if not name.startswith(MASTER_JOINT_ARRAYS):
            assert v.unit == unit, f"{name}: unit {v.unit!r}, the contract says {unit!r}"
    assert byname["Ts"].variability == "fixed"
    for tunable in ("Gp", "wall.shape", "wall.radius", "wall.K1", "wall.K2", "wall.axis[1]"):
        assert byname[tunable].variability == "tunable", tunable


def test_master_joint_variables_carry_the_contract_units(ctl):
    """docs/interface.md: `master.q`, `master.qd` (joint 3: m, m/s), `master.tau` (N·m; joint 3:
    N). A tool that checks units when it connects the master arm's `q`/`tau` needs them."""
    byname = {v.name: v for v in ctl.md.modelVariables}
    wrong = {name: (byname[name].unit, unit) for name, (_, _, unit, _) in CONTRACT.items()
             if name.startswith(MASTER_JOINT_ARRAYS) and byname[name].unit != unit}
    assert not wrong, f"(declared, contract) units: {wrong}"


def test_no_output_depends_directly_on_an_input(ctl):
    outputs = [u for u in ctl.md.outputs]
    names = {u.variable.name for u in outputs}
    assert {n for n, row in CONTRACT.items() if row[0] == "output"} <= names
    assert all(u.dependencies == [] for u in outputs)


# --- life cycle and the response against teleop-core ---

def test_full_life_cycle(ctl, io, reference):
    lines = script(ctl, 100, enable_at=0, clutch=(0, 0))
    fmu = ctl.slave("life")
    fmu.setupExperiment(startTime=0.0, stopTime=0.1)
    io.set_inputs(fmu, lines[0])
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    expected = reference(lines)
    # At startTime the outputs are those of a tick on the start inputs, and no tick counted.
    same([io.outputs(fmu)], expected[:1])
    assert io.ticks(fmu) == 0
    same(drive(fmu, io, lines), expected)
    assert io.ticks(fmu) == 100
    assert fmu.getReal([ctl.vr["time"]])[0] == pytest.approx(0.1, abs=1e-15)
    assert fmu.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(0.1, abs=1e-15)
    fmu.terminate()
    same([io.outputs(fmu)], expected[-1:])  # final values stay readable
    fmu.freeInstance()


def test_the_response_equals_teleop_cores_tick(ctl, io, reference):
    lines = script(ctl, 400, enable_at=30, clutch=(200, 260))
    lines[330]["gp"] = 2.0
    fmu = ready(ctl, "response")
    out = drive(fmu, io, lines)
    same(out, reference(lines))
    # The run shows what it claims: every mode, edges, a slave off target, torques on both.
    modes = [o["mode"] for o in out]
    assert modes[:30] == [0] * 30 and modes[30] == 1 and modes[200] == 2 and modes[260] == 1
    assert all(o["status"] & 6 == 0 for o in out), "the target stayed reachable"
    assert max(o["err_pos"] for o in out[30:]) > 1e-3
    assert max(abs(o["slave_tau"][1]) for o in out[30:]) > 1.0
    assert max(abs(o["master_tau"][2]) for o in out[30:]) > 0.01
    x = [o["x_sd"] for o in out]
    assert all(x[k] == x[200] for k in range(200, 260)), "the clutch holds the target"
    fmu.freeInstance()


def closed_form_ticks(n_steps, h, ts):
    """Ticks t_j = start + j Ts run by the end of step n (step n covers [n h, (n+1) h)), and
    the step that contains each tick — exact rational arithmetic, not the FMU's floats."""
    h, ts = Fraction(str(h)), Fraction(str(ts))
    by_end = [math.ceil((n + 1) * h / ts) for n in range(n_steps)]
    step_of = [int(j * ts // h) for j in range(by_end[-1])]
    return by_end, step_of


@pytest.mark.parametrize("ts,h,start", [(0.001, 0.0005, 0.0), (0.001, 0.005, 0.0),
                                        (0.001, 0.0015, 0.0), (0.002, 0.001, 0.25),
                                        (0.001, 0.001, 0.3)])
def test_ticks_fall_on_start_time_plus_k_ts_with_inputs_held(ctl, io, reference, ts, h, start):
    steps = 80
    lines = script(ctl, steps, enable_at=5, clutch=(0, 0))  # inputs change at every step
    by_end, step_of = closed_form_ticks(steps, h, ts)
    expected = reference([lines[s] for s in step_of], ts=ts)
    fmu = ready(ctl, "ticks", start=start, reals={"Ts": ts})
    for n, line in enumerate(lines):
        io.set_inputs(fmu, line)
        fmu.doStep(start + n * h, h)
        assert io.ticks(fmu) == by_end[n], f"step {n}"
        same([io.outputs(fmu)], [expected[by_end[n] - 1]])
    fmu.freeInstance()


def test_half_steps_tick_every_other_step_and_5_ms_steps_tick_five_times(ctl, io):
    half = ready(ctl, "half")
    lines = script(ctl, 10)
    for n, line in enumerate(lines):
        io.set_inputs(half, line)
        half.doStep(n * 0.0005, 0.0005)
        assert io.ticks(half) == n // 2 + 1
    five = ready(ctl, "five")
    for n, line in enumerate(lines):
        io.set_inputs(five, line)
        five.doStep(n * 0.005, 0.005)
        assert io.ticks(five) == 5 * (n + 1)
    half.freeInstance()
    five.freeInstance()


def test_a_gp_change_gives_no_jump_and_then_scales_the_master_displacement(ctl, io, reference):
    change, n = 120, 240
    lines = script(ctl, n, enable_at=0, clutch=(0, 0), master=ramp(2, 0.010, n, 0))
    for k, line in enumerate(lines):  # and a sideways motion of joint 1, for a 2-D path
        line["master_q"][0] = q12(0.004 * k / n)
        line["master_qd"][0] = q12(0.004 / (n * TS))
    lines[change]["gp"] = 3.0
    fmu = ready(ctl, "gp")
    out = drive(fmu, io, lines)
    same(out, reference(lines))
    x_sd = [o["x_sd"] for o in out]
    x_m = [o["x_m"] for o in out]

    def moved(x, a, b):
        return [x[b][i] - x[a][i] for i in range(3)]

    # Without the re-anchoring the target would jump by (3 - 1) x the master's displacement.
    would_jump = 2 * math.dist(x_m[change], x_m[0])
    assert would_jump > 8e-3
    # With it, the change tick targets the held pose (to the IK's rounding): the master's
    # motion over that tick (~40 µm here) is not passed on either.
    assert math.dist(x_sd[change], x_sd[change - 1]) < 1e-9
    for k in range(1, change):
        assert moved(x_sd, 0, k) == pytest.approx(moved(x_m, 0, k), abs=1e-12)
    for k in range(change + 1, n):
        assert moved(x_sd, change, k) == pytest.approx([3 * d for d in moved(x_m, change, k)],
                                                       abs=1e-12)
    fmu.freeInstance()


# --- walls ---

def jacobian(reference, q, step=1e-6):
    """d x_m / d q of the master by central differences of its forward kinematics (the
    reference program's `x_m`, disabled ticks so nothing else happens)."""
    lines = []
    for j in range(6):
        for s in (step, -step):
            qq = list(q)
            qq[j] += s
            lines.append({"master_q": qq, "master_qd": [0.0] * 6, "slave_theta": [0.0] * 6,
                          "slave_thetad": [0.0] * 6, "enable": False, "clutch": False})
    x = [o["x_m"] for o in reference(lines)]
    return [[(x[2 * j][r] - x[2 * j + 1][r]) / (2 * step) for j in range(6)] for r in range(3)]


@pytest.mark.parametrize("gp", [1.0, 2.0])
def test_the_papers_cylinder_pushes_back_with_j_transpose_f(ctl, io, reference, gp):
    spec = json.loads(PAPER_CYLINDER.read_text())
    wall = spec["walls"][0]
    assert wall["shape"] == "cylinder" and wall["radius"] == 0.010  # 20 mm diameter
    ramp_ticks, hold = 150, 30
    # The master moves along x (its prismatic joint 3) so that the target goes 15 mm from
    # the axis in the slave's workspace: 5 mm beyond the wall.
    lines = script(ctl, ramp_ticks + hold, enable_at=0, clutch=(0, 0),
                   master=ramp(2, 0.015 / gp, ramp_ticks, hold), slave_offset=0.0)
    reals = {"Gp": gp, "wall.radius": wall["radius"], "wall.K1": wall["k1"], "wall.K2": wall["k2"]}
    for i in range(3):
        reals[f"wall.center[{i + 1}]"] = wall["center"][i]
        reals[f"wall.axis[{i + 1}]"] = wall["axis"][i]
    fmu = ready(ctl, "wall", reals=reals, integers={"wall.shape": 1})
    out = drive(fmu, io, lines)
    same(out, reference(lines, gp=gp, walls=[wall]))

    # The slave-side constraint: the slave's target x_sd never leaves the working area, while
    # the stick's image goes 5 mm beyond it (wall.penetration); no force without contact.
    c, a, r = wall["center"], wall["axis"], wall["radius"]

    def from_axis(x):
        d = [x[i] - c[i] for i in range(3)]
        along = sum(d[i] * a[i] for i in range(3))
        return math.hypot(*[d[i] - along * a[i] for i in range(3)])

    for k, o in enumerate(out):
        assert from_axis(o["x_sd"]) <= r + 1e-9, f"tick {k}: the target left the cylinder"
        if not o["wall_contact"]:
            assert o["wall_f"] == [0.0, 0.0, 0.0] and o["wall_penetration"] == 0.0, f"tick {k}"
    held = out[-1]
    # Bit 16: the paper's wall needs K1 Ts / 2 + K2 = 1.5 N.s/m (and the free-space damper's
    # 2 N.s/m) of physical damping; the modelled master has a few mN.s/m at the stick.
    assert held["wall_contact"] and held["status"] & 16 == 16
    d = [held["x_sd"][i] - c[i] for i in range(3)]
    dist = math.hypot(d[0], d[1])
    assert dist == pytest.approx(r, abs=1e-8)  # on the wall
    # The image 15 mm from the axis: 5 mm beyond (the proxy is kept 1 nm inside the wall).
    assert held["wall_penetration"] == pytest.approx(0.005, abs=2e-9)
    # At rest: F = K1 (penetration / G_p) n, n pointing back to the axis.
    push = wall["k1"] * held["wall_penetration"] / gp
    assert held["wall_f"] == pytest.approx([-push * d[0] / dist, -push * d[1] / dist, 0.0],
                                           abs=1e-9)
    # And the master's torques are J^T F (no damping at rest), plus the virtual static
    # friction on the slider the ramp moved: it came to rest moving outward (+x), and the
    # friction's spring, dragged along, holds it with its breakaway (controller.json).
    J = jacobian(reference, lines[-1]["master_q"])
    jtf = [sum(J[r][j] * held["wall_f"][r] for r in range(3)) for j in range(6)]
    settings = json.loads((ROOT / "teleop-core" / "data" / "controller.json").read_text())
    breakaway = settings["master_stiction"]["joints"][2]["breakaway"]
    assert settings["master_stiction"]["enabled"] and breakaway > 0
    jtf[2] -= breakaway
    assert held["master_tau"] == pytest.approx(jtf, abs=1e-6)
    assert abs(held["master_tau"][2]) > 0.9 * push  # joint 3 (along x) carries the push
    fmu.freeInstance()


@pytest.mark.parametrize("device_damping,flagged", [(0.0, True), (3.0, True), (4.0, False)])
def test_the_devices_own_damping_counts_in_the_walls_passivity(ctl, io, device_damping, flagged):
    # The paper's cylinder needs K1 Ts / 2 + K2 = 1.5 N.s/m, and the free-space damper's
    # 2 N.s/m, of physical damping: 3.5 N.s/m. The modelled master has a few mN.s/m at the
    # stick; a damper on the handle (master.device_damping) of 4 N.s/m makes the bound hold,
    # 3 N.s/m does not.
    wall = json.loads(PAPER_CYLINDER.read_text())["walls"][0]
    lines = script(ctl, 180, enable_at=0, clutch=(0, 0), master=ramp(2, 0.015, 150, 30), slave_offset=0.0)
    reals = {"wall.radius": wall["radius"], "wall.K1": wall["k1"], "wall.K2": wall["k2"],
             "master.device_damping": device_damping}
    for i in range(3):
        reals[f"wall.center[{i + 1}]"] = wall["center"][i]
        reals[f"wall.axis[{i + 1}]"] = wall["axis"][i]
    fmu = ready(ctl, "device_damping", reals=reals, integers={"wall.shape": 1})
    held = drive(fmu, io, lines)[-1]
    assert held["wall_contact"]
    assert (held["status"] & 16 == 16) == flagged, held["status"]
    fmu.freeInstance()


# --- FMU state, reset, instances, threads ---

def test_get_and_set_fmu_state_gives_an_identical_continuation(ctl, io, reference):
    lines = script(ctl, 300, enable_at=20, clutch=(220, 250))
    fmu = ready(ctl, "state")
    first = drive(fmu, io, lines[:150])
    state = fmu.getFMUstate()
    second = drive(fmu, io, lines[150:], start=0.150)
    drive(fmu, io, script(ctl, 50, enable_at=0, clutch=(10, 20)), start=0.300)  # wander off
    fmu.setFMUstate(state)
    again = drive(fmu, io, lines[150:], start=0.150)
    assert again == second
    same(first + second, reference(lines))
    fmu.freeFMUstate(state)
    fmu.freeInstance()


def test_a_serialized_state_restores_into_a_second_instance(ctl, io):
    lines = script(ctl, 300, enable_at=20, clutch=(220, 250))
    lines[100]["gp"] = 2.0
    a = ready(ctl, "ser_a")
    drive(a, io, lines[:150])
    state = a.getFMUstate()
    blob = a.serializeFMUstate(state)
    expected = drive(a, io, lines[150:], start=0.150)
    b = ready(ctl, "ser_b", reals={"Gp": 3.0}, integers={"wall.shape": 3})
    drive(b, io, lines[:10])
    restored = b.deSerializeFMUstate(blob)
    assert b.serializeFMUstate(restored) == blob
    b.setFMUstate(restored)
    assert b.getReal([ctl.vr["Gp"]]) == [2.0]
    assert drive(b, io, lines[150:], start=0.150) == expected
    a.freeFMUstate(state)
    b.freeFMUstate(restored)
    a.freeInstance()
    b.freeInstance()


def test_a_state_taken_before_initialization_restores(ctl, io, reference):
    """FMI 2.0 allows fmi2GetFMUstate/fmi2SetFMUstate in Instantiated and Initialization Mode:
    going back to such a state must work and then run as a fresh instance does."""
    lines = script(ctl, 50, enable_at=5, clutch=(0, 0))
    fmu = ctl.slave("early")
    instantiated = fmu.getFMUstate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    initializing = fmu.getFMUstate()
    fmu.exitInitializationMode()
    expected = reference(lines)
    same(drive(fmu, io, lines), expected)
    fmu.setFMUstate(initializing)
    fmu.exitInitializationMode()
    same(drive(fmu, io, lines), expected)
    fmu.setFMUstate(instantiated)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    same(drive(fmu, io, lines), expected)
    fmu.freeInstance()


def test_reset_then_rerun_is_identical(ctl, io):
    lines = script(ctl, 200, enable_at=20, clutch=(120, 150))
    fmu = ready(ctl, "reset", reals={"Gp": 1.5})
    first = drive(fmu, io, lines)
    fmu.reset()
    fmu.setReal([ctl.vr["Gp"]], [1.5])
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    assert drive(fmu, io, lines) == first
    fmu.freeInstance()


def test_two_instances_with_different_gains_do_not_interfere(ctl, io, reference):
    lines = script(ctl, 200, enable_at=10, clutch=(120, 150))
    a = ready(ctl, "gp1", reals={"Gp": 1.0})
    b = ready(ctl, "gp3", reals={"Gp": 3.0})
    out_a, out_b = [], []
    for n, line in enumerate(lines):  # interleaved, step by step
        out_a += drive(a, io, [line], start=n * TS)
        out_b += drive(b, io, [line], start=n * TS)
    same(out_a, reference(lines, gp=1.0))
    same(out_b, reference(lines, gp=3.0))
    assert out_a[-1]["x_sd"] != out_b[-1]["x_sd"]
    a.freeInstance()
    b.freeInstance()


def test_an_instance_stepped_from_a_second_thread(ctl, io):
    lines = script(ctl, 200, enable_at=10, clutch=(120, 150))
    main = ready(ctl, "main_thread")
    expected = drive(main, io, lines)
    other = ready(ctl, "second_thread")
    result = {}

    def work():
        try:
            result["out"] = drive(other, io, lines)
        except Exception as e:  # reported below, on the test's thread
            result["error"] = e

    worker = threading.Thread(target=work)
    worker.start()
    worker.join()
    assert "error" not in result, result.get("error")
    assert result["out"] == expected
    drive(other, io, lines[:1], start=0.2)  # and back on the creating thread
    main.freeInstance()
    other.freeInstance()


# --- misuse: each refused with fmi2Error/fmi2Discard and a log line; the process survives ---

def test_calls_out_of_order_are_refused(ctl):
    fmu = ctl.slave("order")
    assert "not allowed in state Instantiated" in refused(fmu, fmu.doStep, 0.0, TS)
    assert "not allowed in state Instantiated" in refused(fmu, fmu.exitInitializationMode)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    assert "call fmi2ExitInitializationMode first" in refused(fmu, fmu.doStep, 0.0, TS)
    fmu.exitInitializationMode()
    assert "only inputs and tunable parameters" in refused(fmu, fmu.setReal, [ctl.vr["Ts"]], [0.002])
    assert "causality=output" in refused(fmu, fmu.setReal, [ctl.vr["x_sd[1]"]], [0.0])
    fmu.doStep(0.0, TS)
    fmu.terminate()
    assert "state Terminated" in refused(fmu, fmu.doStep, TS, TS)
    fmu.freeInstance()


def test_unknown_value_references_are_refused(ctl):
    fmu = ready(ctl, "vr")
    top = max(v.valueReference for v in ctl.md.modelVariables)
    assert f"unknown value reference {top + 1}" in refused(fmu, fmu.getReal, [top + 1])
    assert "unknown value reference 100000" in refused(fmu, fmu.setReal, [100000], [1.0])
    assert "not Boolean" in refused(fmu, fmu.getBoolean, [ctl.vr["x_sd[1]"]])
    fmu.doStep(0.0, TS)
    fmu.freeInstance()


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_inputs_are_refused_and_change_nothing(ctl, io, reference, bad):
    lines = script(ctl, 40, enable_at=0, clutch=(0, 0))
    fmu = ready(ctl, "nan")
    out = []
    for n, line in enumerate(lines):
        io.set_inputs(fmu, line)
        if n == 20:
            for name in ("master.q[1]", "master.qd[3]", "slave.theta[2]", "slave.thetad[6]"):
                msg = refused(fmu, fmu.setReal, [ctl.vr[name]], [bad])
                assert f"for `{name}`" in msg and "is not finite" in msg
        fmu.doStep(n * TS, TS)
        out.append(io.outputs(fmu))
    same(out, reference(lines))
    fmu.freeInstance()


@pytest.mark.parametrize("h", [0.0, -TS])
def test_zero_and_negative_step_sizes_are_refused(ctl, h):
    fmu = ready(ctl, "h")
    assert "must be finite and > 0" in refused(fmu, fmu.doStep, 0.0, h)
    fmu.doStep(0.0, TS)
    fmu.freeInstance()


def test_a_wrong_communication_point_is_refused(ctl, io):
    fmu = ready(ctl, "point")
    for n in range(10):
        fmu.doStep(n * TS, TS)
    assert "is not the instance's time" in refused(fmu, fmu.doStep, 0.5, TS)
    assert "is not the instance's time" in refused(fmu, fmu.doStep, 0.009, TS)
    assert io.ticks(fmu) == 10
    fmu.doStep(0.010, TS)
    assert io.ticks(fmu) == 11
    fmu.freeInstance()


def test_a_wrong_guid_gives_no_instance_and_a_log_line(ctl):
    with pytest.raises(Exception, match="Failed to instantiate model"):
        ctl.slave("guid", guid="{00000000-0000-0000-0000-000000000000}")
    msg = ctl.last_log.last()
    assert "does not match" in msg and ctl.md.guid in msg


def test_a_corrupted_fmu_state_is_refused_and_changes_nothing(ctl, io):
    lines = script(ctl, 60, enable_at=5, clutch=(0, 0))
    fmu = ready(ctl, "corrupt")
    drive(fmu, io, lines[:30])
    state = fmu.getFMUstate()
    blob = fmu.serializeFMUstate(state)
    expected = drive(fmu, io, lines[30:], start=0.030)
    fmu.setFMUstate(state)
    for at in (len(blob) // 3, len(blob) - 20):
        bad = bytearray(blob)
        bad[at] ^= 0x40
        assert "checksum mismatch" in refused(fmu, fmu.deSerializeFMUstate, bytes(bad))
    assert "size mismatch" in refused(fmu, fmu.deSerializeFMUstate, blob[:-8])
    assert drive(fmu, io, lines[30:], start=0.030) == expected
    fmu.freeFMUstate(state)
    fmu.freeInstance()


def test_an_invalid_wall_change_is_refused_at_set_and_the_controller_goes_on(ctl, io, reference):
    """A tunable change the controller cannot take (a zero cylinder axis) is refused by
    fmi2SetReal itself: fmi2Error, a log line, the old values kept, the instance still in
    StepComplete, and the run goes on exactly as with the old (valid) wall."""
    lines = script(ctl, 80, enable_at=5, clutch=(0, 0))
    fmu = ready(ctl, "axis")
    out = drive(fmu, io, lines[:40])
    io.set_inputs(fmu, lines[40])
    fmu.setInteger([ctl.vr["wall.shape"]], [1])
    axis = [ctl.vr[f"wall.axis[{i}]"] for i in (1, 2, 3)]
    msg = refused(fmu, fmu.setReal, axis, [0.0, 0.0, 0.0])
    assert "wall" in msg and "axis" in msg
    assert list(fmu.getReal(axis)) == [0.0, 0.0, 1.0]
    out += drive(fmu, io, lines[40:], start=0.040)
    same(out, reference(lines[:40] + [dict(lines[40], walls=[paper_cylinder()])] + lines[41:]))
    fmu.freeInstance()


def paper_cylinder():
    return json.loads(PAPER_CYLINDER.read_text())["walls"][0]


def test_an_invalid_wall_change_does_not_cost_an_importer_without_fmu_state_its_run(ctl, io):
    """docs/interface.md: misuse is answered and loses nothing. Most importers have no
    FMU state; for them a step refused with fmi2Discard/fmi2Error ends the run (StepFailed
    and Error allow no fmi2SetReal and no fmi2DoStep, only fmi2Reset). So a bad wall must be
    refused where the importer can still fix it: at fmi2SetReal (fmi2Error, the value kept),
    or at the step with fmi2OK/fmi2Warning, a log line and the previous walls kept."""
    fmu = ready(ctl, "axis_fix")
    fmu.doStep(0.0, TS)
    axis = [ctl.vr[f"wall.axis[{i}]"] for i in (1, 2, 3)]
    fmu.setReal(axis, [0.0, 0.0, 0.0])  # no wall yet (shape 0): nothing is wrong so far
    before = len(fmu.log)
    try:
        fmu.setInteger([ctl.vr["wall.shape"]], [1])
        fmu.doStep(TS, TS)
    except FMICallException as e:
        if e.function == "fmi2DoStep":
            pytest.fail(f"the step was refused ({e}): {fmu.log.messages()[before:]}")
        assert e.status == fmi2Error  # refused at fmi2SetInteger, which changes nothing
    assert any("wall" in m for m in fmu.log.messages()[before:]), "a refusal must say why"
    fmu.setReal(axis, [0.0, 0.0, 1.0])
    fmu.setInteger([ctl.vr["wall.shape"]], [1])
    t = fmu.getReal([ctl.vr["time"]])[0]
    fmu.doStep(t, TS)
    assert io.ticks(fmu) == round(t / TS) + 1
    fmu.freeInstance()


@pytest.mark.parametrize("name,value,why", [("Gp", 0.001, "below min = 0.01"),
                                            ("Gp", 1000.0, "above max = 100"),
                                            ("wall.radius", -0.01, "below min = 0")])
def test_parameters_out_of_their_range_are_refused(ctl, name, value, why):
    fmu = ready(ctl, "range")
    before = fmu.getReal([ctl.vr[name]])
    msg = refused(fmu, fmu.setReal, [ctl.vr[name]], [value])
    assert f"for `{name}`" in msg and why in msg
    assert fmu.getReal([ctl.vr[name]]) == before
    fmu.doStep(0.0, TS)
    fmu.freeInstance()


@pytest.mark.parametrize("name,value", [("orientation_mode", 3), ("orientation_mode", 0),
                                        ("wall.shape", 10), ("wall.shape", -1)])
def test_integer_parameters_out_of_their_range_are_refused(ctl, name, value):
    fmu = ready(ctl, "range_int")
    msg = refused(fmu, fmu.setInteger, [ctl.vr[name]], [value])
    assert f"for `{name}`" in msg
    fmu.doStep(0.0, TS)
    fmu.freeInstance()
