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
KINDS = ("Real", "Integer", "Boolean")
CTYPE = {"Real": ctypes.c_double, "Integer": ctypes.c_int, "Boolean": ctypes.c_int}


def load_system(path, fmu_dir):
    """(components [(name, fmu path)], connections [((comp, var), (comp, var))]) of system.json."""
    s = json.loads(pathlib.Path(path).read_text())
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
    """A scenario file (cosim/data/scenarios/*.json)."""

    def __init__(self, path):
        path = pathlib.Path(path)
        d = json.loads(path.read_text())
        self.path = path
        self.name = d["name"]
        self.system = (path.parent / d["system"]).resolve()
        self.start, self.stop, self.step = d["start_time"], d["stop_time"], d["step"]
        self.init = d.get("init", "propagate")
        self.settings = []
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

    def __init__(self, system_file, fmu_dir=ROOT / "dist", signals=None):
        comps, links = load_system(system_file, fmu_dir)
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
    cosim = cosim or Cosim(scenario.system, fmu_dir, signals)
    try:
        return cosim.run(scenario.start, scenario.stop if stop is None else stop, scenario.step, scenario.settings, scenario.init)
    finally:
        if own:
            cosim.close()


def column(names, rows, name):
    return rows[:, names.index(name)]


def metrics(scenario, names, rows):
    """The paper's metrics, computed here independently of the Rust code: max err.pos and
    err.rot after the settling time; boundary reached (penetration within tolerance) and
    kept (stays within until the end)."""
    m = scenario.metrics
    t = column(names, rows, "time")
    out = {}
    after = t >= t[0] + m["settle"] - 1e-12
    if "tracking" in m and m["tracking"] is not None:
        pos = column(names, rows, "controller.err.pos")[after]
        rot = column(names, rows, "controller.err.rot")[after]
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
    return out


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
