"""The project's closed loop through fmpy: a second, independent implementation of the Rust
runner's Jacobi master (cosim/src/runner.rs), for cross-checks, sweeps and benchmarks.

Reads the same files: cosim/data/system.json (FMUs from a folder, default dist/) and the
scenario files. Jacobi order at each communication point t_k = t0 + k h: every FMU steps on
the inputs set at t_k; then all outputs are read; then every connection is applied; the row
of t_{k+1} is recorded. Initialization: parameters after instantiation; in Initialization
Mode the outputs are passed along the connections (one round per component) before
fmi2ExitInitializationMode ("propagate"), or every connected input is 0 / false in the first
step ("zero", as fmpy.ssp.simulate_ssp does).

Calls go through fmpy's FMU2Slave bindings with value-reference and value arrays built once
(fmi2GetReal(c, vr, n, values) on ctypes arrays viewed by numpy), so the loop is as fast as
Python allows.
"""

import ctypes
import json
import math
import pathlib
import shutil
import tempfile

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

ROOT = pathlib.Path(__file__).resolve().parents[2]
# The controller's nominal numbers (gains, mapping frames), for the mapping of the true poses.
CONTROLLER_JSON = ROOT / "teleop-core" / "data" / "controller.json"
KINDS = ("Real", "Integer", "Boolean")
CTYPE = {"Real": ctypes.c_double, "Integer": ctypes.c_int, "Boolean": ctypes.c_int}


def load_system(system, fmu_dir):
    """(components [(name, fmu path)], connections [((comp, var), (comp, var))]) of a system:
    the path of a system.json or its parsed contents."""
    s = system if isinstance(system, dict) else json.loads(pathlib.Path(system).read_text())
    comps = [(c["name"], pathlib.Path(fmu_dir) / c["fmu"]) for c in s["components"]]
    links = []
    for c in s["connections"]:
        (fc, fv), (tc, tv) = c["from"], c["to"]
        if "size" in c:
            links += [((fc, f"{fv}[{i}]"), (tc, f"{tv}[{i}]")) for i in range(1, c["size"] + 1)]
        else:
            links.append(((fc, fv), (tc, tv)))
    return comps, links


def settings_of(component, variable, value):
    """[(component, variable, value)], a list expanding to variable[1..n]."""
    if isinstance(value, list):
        return [(component, f"{variable}[{i + 1}]", v) for i, v in enumerate(value)]
    return [(component, variable, value)]


class Scenario:
    """A scenario file (cosim/data/scenarios/*.json), with every file it names read: the
    system's wiring (`system_spec`) and the controller's numbers (`controller`), so that a
    scenario pickled to a machine without this checkout runs there."""

    def __init__(self, path):
        path = pathlib.Path(path)
        d = json.loads(path.read_text())
        self.path = path
        self.name = d["name"]
        self.system = (path.parent / d["system"]).resolve()
        self.system_spec = json.loads(self.system.read_text())
        self.controller = json.loads(CONTROLLER_JSON.read_text())
        self.start, self.stop, self.step = d["start_time"], d["stop_time"], d["step"]
        self.init = d.get("init", "propagate")
        self.settings = []
        # Included parameter sets (a calibration, say) first, then the scenario's own.
        for included in d.get("include", []):
            for comp, vs in json.loads((path.parent / included).read_text())["parameters"].items():
                for var, v in vs.items():
                    self.settings += settings_of(comp, var, v)
        for comp, vs in d["parameters"].items():
            for var, v in vs.items():
                self.settings += settings_of(comp, var, v)
        self.metrics = d["metrics"]

    def value(self, component, variable):
        for c, v, x in reversed(self.settings):
            if (c, v) == (component, variable):
                return x
        return None

    def steps(self):
        return int(round((self.stop - self.start) / self.step))


class _Bank:
    """Value references and a ctypes value array of one type, with a numpy view."""

    def __init__(self, kind, vrs):
        n = len(vrs)
        self.kind = kind
        self.n = n
        self.vr = (ctypes.c_uint * max(n, 1))(*vrs)
        self.c = (CTYPE[kind] * max(n, 1))()
        self.view = np.ctypeslib.as_array(self.c)[:n]


class _Component:
    def __init__(self, name, fmu_path, tmp):
        md = read_model_description(str(fmu_path), validate=False)
        self.name = name
        self.vars = {v.name: v for v in md.modelVariables}
        self.order = [v for v in md.modelVariables if v.type in ("Real", "Integer", "Boolean", "Enumeration")]
        unzip = extract(str(fmu_path), unzipdir=str(pathlib.Path(tmp) / name))
        self.fmu = FMU2Slave(
            guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name
        )
        self.fmu.instantiate()
        self.out = {k: [] for k in KINDS}  # value references read after each step
        self.inp = {k: [] for k in KINDS}
        self.extra = {k: [] for k in KINDS}  # recorded non-outputs, read after the inputs are set

    def var(self, name):
        if name not in self.vars:
            raise KeyError(f"component `{self.name}` has no variable `{name}`")
        return self.vars[name]

    def kind(self, name):
        t = self.var(name).type
        return "Integer" if t == "Enumeration" else t

    def slot(self, side, name):
        v = self.var(name)
        lst = {"out": self.out, "in": self.inp, "extra": self.extra}[side][self.kind(name)]
        if v.valueReference not in lst:
            lst.append(v.valueReference)
        return lst.index(v.valueReference)

    def finish_wiring(self):
        self.out_b = {k: _Bank(k, self.out[k]) for k in KINDS}
        self.in_b = {k: _Bank(k, self.inp[k]) for k in KINDS}
        self.extra_b = {k: _Bank(k, self.extra[k]) for k in KINDS}

    def set(self, name, value):
        kind = self.kind(name)
        vr = [self.var(name).valueReference]
        if kind == "Real":
            self.fmu.setReal(vr, [float(value)])
        elif kind == "Integer":
            if float(value) != int(value):
                raise ValueError(f"{self.name}.{name}: {value} is not an integer")
            self.fmu.setInteger(vr, [int(value)])
        else:
            self.fmu.setBoolean(vr, [bool(value)])

    def _batch(self, banks, calls):
        c = self.fmu.component
        for kind, call in zip(KINDS, calls):
            b = banks[kind]
            if b.n:
                call(c, b.vr, b.n, b.c)

    def read(self, extra=False):
        f = self.fmu
        self._batch(self.extra_b if extra else self.out_b, (f.fmi2GetReal, f.fmi2GetInteger, f.fmi2GetBoolean))

    def write(self):
        f = self.fmu
        self._batch(self.in_b, (f.fmi2SetReal, f.fmi2SetInteger, f.fmi2SetBoolean))


class Cosim:
    """The loaded, wired system; run() as often as needed (instances reset in between)."""

    def __init__(self, system, fmu_dir=ROOT / "dist", signals=None):
        comps, links = load_system(system, fmu_dir)
        self._tmp = tempfile.mkdtemp(prefix="fmpy_cosim_")
        self.components = [_Component(n, p, self._tmp) for n, p in comps]
        by = {c.name: c for c in self.components}
        # links per (destination, kind): arrays of destination slots, sources (component, slot)
        raw = []
        for (fc, fv), (tc, tv) in links:
            src, dst = by[fc], by[tc]
            if src.var(fv).causality != "output" or dst.var(tv).causality != "input":
                raise ValueError(f"{fc}.{fv} -> {tc}.{tv}: not output -> input")
            if src.kind(fv) != dst.kind(tv):
                raise ValueError(f"{fc}.{fv} -> {tc}.{tv}: types differ")
            raw.append((dst, dst.slot("in", tv), src, src.slot("out", fv), src.kind(fv)))
        taps = []
        if signals is None:
            wanted = [(c, v.name) for c in self.components for v in c.order if v.causality == "output"]
        else:
            wanted = []
            for s in signals:
                comp, var = s.split(".", 1)
                c = by[comp]
                if var in c.vars:
                    wanted.append((c, var))
                else:
                    elems = []
                    while f"{var}[{len(elems) + 1}]" in c.vars:
                        elems.append(f"{var}[{len(elems) + 1}]")
                    if not elems:
                        c.var(var)
                    wanted += [(c, e) for e in elems]
        for c, var in wanted:
            side = "out" if c.var(var).causality == "output" else "extra"
            taps.append((c, c.kind(var), side, c.slot(side, var), f"{c.name}.{var}"))
        for c in self.components:
            c.finish_wiring()
        self.names = ["time"] + [t[4] for t in taps]
        # Group the links: for each (dst, kind, src) one fancy-index copy.
        groups = {}
        for dst, ds, src, ss, kind in raw:
            groups.setdefault((id(dst), kind, id(src)), (dst, kind, src, [], []))
            g = groups[(id(dst), kind, id(src))]
            g[3].append(ds)
            g[4].append(ss)
        self.copies = [
            (dst.in_b[kind].view, np.array(d, dtype=np.intp), src.out_b[kind].view, np.array(s, dtype=np.intp))
            for dst, kind, src, d, s in groups.values()
        ]
        self.taps = [((c.out_b if side == "out" else c.extra_b)[kind].view, slot) for c, kind, side, slot, _ in taps]
        self.used = False

    def _propagate(self, zero=False):
        for dv, di, sv, si in self.copies:
            dv[di] = 0 if zero else sv[si]
        for c in self.components:
            c.write()
            c.read(extra=True)

    def _read(self):
        for c in self.components:
            c.read()

    def run(self, start, stop, step, settings=(), init="propagate"):
        """(names, rows): rows[k] = [t_k, signals...] for k = 0..n."""
        n = int(round((stop - start) / step))
        if self.used:
            for c in self.components:
                c.fmu.reset()
        self.used = True
        by = {c.name: c for c in self.components}
        for comp, var, value in settings:
            by[comp].set(var, value)
        for c in self.components:
            c.fmu.setupExperiment(startTime=start, stopTime=stop)
            c.fmu.enterInitializationMode()
        if init == "propagate":
            for _ in self.components:
                self._read()
                self._propagate()
        for c in self.components:
            c.fmu.exitInitializationMode()
        self._read()
        self._propagate(zero=(init == "zero"))
        rows = np.empty((n + 1, len(self.names)))
        taps = self.taps
        cols = range(1, len(self.names))

        def record(k, t):
            row = rows[k]
            row[0] = t
            for j, (view, slot) in zip(cols, taps):
                row[j] = view[slot]

        record(0, start)
        comps = [(c.fmu, c.fmu.component) for c in self.components]
        for k in range(n):
            t = start + k * step
            for f, c in comps:
                status = f.fmi2DoStep(c, t, step, 1)
                if status > 1:  # fmi2OK 0, fmi2Warning 1
                    raise RuntimeError(f"fmi2DoStep at t = {t} returned {status}")
            self._read()
            self._propagate()
            record(k + 1, start + (k + 1) * step)
        for c in self.components:
            c.fmu.terminate()
        return self.names, rows

    def close(self):
        for c in self.components:
            c.fmu.freeInstance()
        shutil.rmtree(self._tmp, ignore_errors=True)


def run_scenario(scenario, fmu_dir=ROOT / "dist", signals=None, cosim=None, stop=None):
    """Runs a Scenario; returns (names, rows)."""
    own = cosim is None
    cosim = cosim or Cosim(scenario.system_spec, fmu_dir, signals)
    try:
        return cosim.run(scenario.start, scenario.stop if stop is None else stop, scenario.step, scenario.settings, scenario.init)
    finally:
        if own:
            cosim.close()


def column(names, rows, name):
    return rows[:, names.index(name)]


# --- the mapping of the master's true pose, written here again from the paper's formulas (for
# tracking errors from the plants' true poses, as cosim/src/truth.rs computes them) ---


def _skew(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _exp(w):
    t = np.linalg.norm(w)
    if t < 1e-12:
        return np.eye(3) + _skew(w)
    k = _skew(w / t)
    return np.eye(3) + math.sin(t) * k + (1.0 - math.cos(t)) * k @ k


def _log(r):
    """Rotation vector of r, angle in [0, pi]: from the skew part where the angle's sine is
    not small, else (within 1e-3 rad of pi) the eigenvector of eigenvalue 1."""
    v = 0.5 * np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    s = float(np.linalg.norm(v))
    t = math.atan2(s, 0.5 * (r[0, 0] + r[1, 1] + r[2, 2] - 1.0))
    if t < 1e-9:
        return v
    if t < math.pi - 1e-3:
        return v * (t / s)
    vals, vecs = np.linalg.eig(r)
    axis = np.real(vecs[:, np.argmin(np.abs(vals - 1.0))])
    axis /= np.linalg.norm(axis)
    # The sign that turns by +t about the axis.
    if np.linalg.norm(_exp(axis * t) - r) > np.linalg.norm(_exp(-axis * t) - r):
        axis = -axis
    return axis * t


def _angle(a, b):
    """The angle of a b^T from both its cosine (the trace) and its sine (the skew part): exact
    at every angle, and no eigenvectors (the sweeps' metrics call it on every row)."""
    r = a @ b.T
    s = 0.5 * math.sqrt((r[2, 1] - r[1, 2]) ** 2 + (r[0, 2] - r[2, 0]) ** 2 + (r[1, 0] - r[0, 1]) ** 2)
    return math.atan2(s, 0.5 * (r[0, 0] + r[1, 1] + r[2, 2] - 1.0))


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _zyz(r, alpha_hint):
    """Craig's Z-Y-Z angles; at sin(beta) = 0 alpha keeps the hint."""
    sb = math.hypot(r[2, 0], r[2, 1])
    beta = math.atan2(sb, r[2, 2])
    if sb > 1e-9:
        return math.atan2(r[1, 2], r[0, 2]), beta, math.atan2(r[2, 1], -r[2, 0])
    if r[2, 2] > 0:
        return alpha_hint, 0.0, math.atan2(-r[0, 1], r[0, 0]) - alpha_hint
    return alpha_hint, math.pi, math.atan2(r[0, 1], -r[0, 0]) + alpha_hint


class TrueMapping:
    """X_sd = X_sr + G_p (X_m - X_mr); R_sd by the SO(3) scaling (mode 2) or the paper's Z-Y-Z
    differences (mode 1) in the mapping frames F_m, F_s (angles of R F, target R(e) F_s^T)."""

    def __init__(self, scenario):
        c = scenario.controller
        v = lambda name, default: default if scenario.value("controller", name) is None else scenario.value("controller", name)
        self.gp = float(v("Gp", c["gp"]))
        follows = v("Gr_follows_Gp", c["gr"] is None)
        self.gr = self.gp if follows else float(v("Gr", c["gr"]))
        self.mode = int(v("orientation_mode", c["orientation_mode"]))
        frame = lambda key: np.array([[v(f"mapping.{key}[{3 * i + j + 1}]", c["mapping"][key][i][j]) for j in range(3)] for i in range(3)], float)
        self.fm, self.fs = frame("frame_m"), frame("frame_s")

    def anchor(self, xm, rm, xs, rs):
        self.xm0, self.rm0, self.xs0, self.rs0 = xm, rm, xs, rs
        self.em0 = _zyz(rm @ self.fm, 0.0)
        self.es0 = _zyz(rs @ self.fs, 0.0)
        self.alpha = self.em0[0]

    def target(self, xm, rm):
        x = self.xs0 + self.gp * (xm - self.xm0)
        if self.mode == 2:
            return x, _exp(self.gr * _log(rm @ self.rm0.T)) @ self.rs0
        e = _zyz(rm @ self.fm, self.alpha)
        self.alpha = e[0]
        d = (_wrap(e[0] - self.em0[0]), e[1] - self.em0[1], _wrap(e[2] - self.em0[2]))
        a, b, g = (self.es0[i] + self.gr * d[i] for i in range(3))
        return x, _rz(a) @ _ry(b) @ _rz(g) @ self.fs.T


def true_errors(scenario, names, rows):
    """|x_sd - x_s| and the angle between R_sd and R_s per row, from master_arm.x/R and
    chula3.x/R, the mapping anchored on the poses the controller's first enabled tick read."""
    mode = column(names, rows, "controller.mode")
    first = int(np.argmax(mode == 1))
    assert mode[first] == 1 and np.all(mode[first:] == 1), "one anchor: enabled from then on"
    vec = lambda comp, var, n: np.stack([column(names, rows, f"{comp}.{var}[{i}]") for i in range(1, n + 1)], axis=1)
    xm, rm = vec("master_arm", "x", 3), vec("master_arm", "R", 9).reshape(-1, 3, 3)
    xs, rs = vec("chula3", "x", 3), vec("chula3", "R", 9).reshape(-1, 3, 3)
    k0 = max(first - 1, 0)
    mapping = TrueMapping(scenario)
    mapping.anchor(xm[k0], rm[k0], xs[k0], rs[k0])
    pos, rot = np.zeros(len(rows)), np.zeros(len(rows))
    for k in range(first, len(rows)):
        x, r = mapping.target(xm[k], rm[k])
        pos[k] = np.linalg.norm(x - xs[k])
        rot[k] = _angle(r, rs[k])
    return pos, rot


def metrics(scenario, names, rows):
    """The paper's metrics, computed here independently of the Rust code: max translation and
    orientation errors after the settling time, from the plants' true poses (true_errors);
    boundary reached (penetration within tolerance) and kept (stays within until the end)."""
    m = scenario.metrics
    t = column(names, rows, "time")
    out = {}
    after = t >= t[0] + m["settle"] - 1e-12
    if "tracking" in m and m["tracking"] is not None:
        pos, rot = true_errors(scenario, names, rows)
        pos, rot = pos[after], rot[after]
        b = m["tracking"]
        out["max_pos"] = float(np.max(pos))
        out["max_rot"] = float(np.max(rot))
        out["tracking_pass"] = bool(
            np.all(np.isfinite(pos)) and out["max_pos"] < b["max_pos"] and out["max_rot"] < math.radians(b["max_rot_deg"])
        )
    if m.get("boundary") is not None:
        b = m["boundary"]
        pen = column(names, rows, "controller.wall.penetration")
        early = t < t[0] + 0.010 - 1e-12
        early[0] = True
        out["start_penetration"] = float(np.max(pen[early]))
        out["max_after_settle"] = float(np.max(pen[after]))
        inside = np.nonzero(pen <= b["tolerance"])[0]
        if len(inside) == 0:
            out.update(reached_at=None, kept=False, max_after=float("nan"))
        else:
            k = inside[0]
            out.update(reached_at=float(t[k]), kept=bool(np.all(pen[k:] <= b["tolerance"])), max_after=float(np.max(pen[k:])))
        out["boundary_pass"] = bool(
            out["start_penetration"] >= b["start_outside"]
            and out["reached_at"] is not None
            and out["reached_at"] <= t[0] + b["reach_within"]
            and out["kept"]
        )
    if m.get("fixture") is not None:
        f = m["fixture"]
        slave = np.stack([column(names, rows, f"chula3.x[{i}]") for i in (1, 2, 3)], axis=1)
        image = np.stack([column(names, rows, f"controller.x_mapped[{i}]") for i in (1, 2, 3)], axis=1)
        later = t >= t[0] + f["from"] - 1e-12
        out["slave_outside"] = float(np.max(region_distance(scenario, slave[later])))
        out["master_penetration"] = float(np.median(region_distance(scenario, image[later])))
        out["fixture_pass"] = bool(out["slave_outside"] <= f["slave_within"])
    return out


def region_distance(scenario, p):
    """Distance of the points `p` (rows) from the allowed region of the controller's `wall.*`
    (shapes 1 cylinder, 2 circular area, 6 line, 7 circle, 8 plane, 9 disc), m."""
    v = lambda n: scenario.value("controller", n)
    shape = int(v("wall.shape"))
    c = np.array([v(f"wall.center[{i}]") for i in (1, 2, 3)])
    a = np.array([v(f"wall.axis[{i}]") for i in (1, 2, 3)])
    a = a / np.linalg.norm(a)
    r = v("wall.radius")
    d = p - c
    h = d @ a
    rho = np.linalg.norm(d - np.outer(h, a), axis=1)
    if shape == 6:
        return np.hypot(rho, np.maximum(np.abs(h) - r, 0.0))
    if shape == 7:
        return np.hypot(rho - r, h)
    if shape == 8:
        return np.abs(h)
    if shape == 9:
        return np.hypot(np.maximum(rho - r, 0.0), h)
    below = np.maximum(-h, 0.0) if shape == 2 else 0.0
    return np.hypot(np.maximum(rho - r, 0.0), below)


def write_csv(path, names, rows):
    with open(path, "w") as f:
        f.write(",".join(names) + "\n")
        for r in rows:
            f.write(",".join(repr(float(x)) for x in r) + "\n")


def read_csv(path):
    text = pathlib.Path(path).read_text().splitlines()
    names = text[0].split(",")
    rows = np.array([[float(x) for x in line.split(",")] for line in text[1:]])
    return names, rows


if __name__ == "__main__":
    import argparse

    p = argparse.ArgumentParser(description="Run a scenario through fmpy (Jacobi) and write its CSV.")
    p.add_argument("scenario")
    p.add_argument("--fmu-dir", default=str(ROOT / "dist"))
    p.add_argument("--out", required=True)
    p.add_argument("--stop", type=float)
    a = p.parse_args()
    s = Scenario(a.scenario)
    names, rows = run_scenario(s, a.fmu_dir, stop=a.stop)
    write_csv(a.out, names, rows)
    print(json.dumps(metrics(s, names, rows)))
