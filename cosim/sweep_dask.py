"""The sweep of `teleop-cosim sweep` through fmpy + dask (as fmpy's parameter-variation
example does): one dask.delayed job per combination of the sweep file's values, each job
runs the scenario with fmpy (cosim/python/fmpy_cosim.py, the same Jacobi master) and
computes the metrics; dask.compute runs them on a local scheduler ("processes", "threads",
"synchronous") or on a cluster given its scheduler address (tcp://host:8786, which needs
dask.distributed installed).

    .venv/bin/python cosim/sweep_dask.py cosim/data/sweeps/grid.json [--scheduler processes]
"""

import argparse
import itertools
import json
import math
import pathlib
import sys

import dask

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent / "python"))
import fmpy_cosim  # noqa: E402

ROOT = fmpy_cosim.ROOT
COLUMNS = ["max_err_pos_mm", "max_err_rot_deg", "reached_s", "kept", "max_penetration_after_settle_mm", "pass", "error"]


def load(sweep_file):
    """(sweep dict, base scenario path, combinations [[value per axis]])."""
    sweep_file = pathlib.Path(sweep_file)
    sw = json.loads(sweep_file.read_text())
    base = (sweep_file.parent / sw["base"]).resolve()
    combos = [list(c) for c in itertools.product(*[a["values"] for a in sw["vary"]])]
    return sw, base, combos


def run_one(base, axes, values, stop, fmu_dir):
    """One combination: the metrics as a dict (or the error)."""
    s = fmpy_cosim.Scenario(base)
    for name, v in zip(axes, values):
        comp, var = name.split(".", 1)
        new = fmpy_cosim.settings_of(comp, var, v)
        keys = {(c, n) for c, n, _ in new}
        s.settings = [x for x in s.settings if (x[0], x[1]) not in keys] + new
    if stop is not None:
        s.stop = stop
    try:
        names, rows = fmpy_cosim.run_scenario(s, fmu_dir)
        m = fmpy_cosim.metrics(s, names, rows)
        m["pass"] = m.get("tracking_pass", True) and m.get("boundary_pass", True)
        return m
    except Exception as e:  # a failed variation is a row of the table, not the end of the sweep
        return {"error": str(e).replace(",", " ").replace("\n", " ")}


def cells(m):
    def num(x, k):
        return "" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x * k:.3f}"

    if "error" in m:
        return [""] * 5 + ["false", m["error"]]
    return [
        num(m.get("max_pos"), 1e3),
        num(m.get("max_rot"), 180 / math.pi),
        num(m.get("reached_at"), 1.0),
        "" if "kept" not in m else str(m["kept"]).lower(),
        num(m.get("max_after_settle"), 1e3),
        str(m["pass"]).lower(),
        "",
    ]


def sweep(sweep_file, scheduler="processes", stop=None, fmu_dir=ROOT / "dist"):
    """(header, rows of cells, raw metrics) of every combination, computed by dask."""
    sw, base, combos = load(sweep_file)
    axes = [a["name"] for a in sw["vary"]]
    stop = sw.get("stop_time") if stop is None else stop
    jobs = [dask.delayed(run_one)(str(base), axes, c, stop, str(fmu_dir)) for c in combos]
    if scheduler.startswith("tcp://"):
        from dask.distributed import Client  # only for a cluster

        with Client(scheduler):
            results = dask.compute(*jobs)
    else:
        results = dask.compute(*jobs, scheduler=scheduler)
    rows = [[json.dumps(v) for v in c] + cells(m) for c, m in zip(combos, results)]
    return axes + COLUMNS, rows, list(results)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("sweep")
    p.add_argument("--scheduler", default="processes", help="processes, threads, synchronous or tcp://host:port")
    p.add_argument("--stop", type=float, help="override the sweep's stop time, s")
    p.add_argument("--fmu-dir", default=str(ROOT / "dist"))
    p.add_argument("--out", help="CSV file (default out/<name>_dask.csv)")
    a = p.parse_args()
    header, rows, _ = sweep(a.sweep, a.scheduler, a.stop, a.fmu_dir)
    width = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    print("  ".join(h.ljust(w) for h, w in zip(header, width)).rstrip())
    print("  ".join("-" * w for w in width))
    for r in rows:
        print("  ".join(c.ljust(w) for c, w in zip(r, width)).rstrip())
    name = json.loads(pathlib.Path(a.sweep).read_text())["name"]
    out = pathlib.Path(a.out or ROOT / "out" / f"{name}_dask.csv")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(",".join(r) for r in [header] + rows) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
