"""The sweep of `teleop-cosim sweep` through fmpy + dask (as fmpy's parameter-variation
example does): one job per combination of the sweep file's values, each runs the scenario with
fmpy (cosim/python/fmpy_cosim.py, the same Jacobi master) and computes the metrics
(cosim/python/sweep_worker.py). The jobs run on a local scheduler ("processes", "threads",
"synchronous"), on a dask.distributed cluster given its scheduler address (tcp://host:8786),
or on a cluster of N local worker processes started for the sweep (--cluster N).

    .venv/bin/python cosim/sweep_dask.py cosim/data/sweeps/grid.json [--scheduler processes]
    .venv/bin/python cosim/sweep_dask.py cosim/data/sweeps/grid.json --cluster 2
    .venv/bin/python cosim/sweep_dask.py cosim/data/sweeps/grid.json --scheduler tcp://host:8786

On a cluster the workers need Python with fmpy and numpy, nothing of this checkout: the two
modules are uploaded to them (an UploadFile worker plugin: also to workers that join later), the
scenario travels read, and the FMUs as bytes, once per worker (Client.scatter). Progress goes
to stderr, with the dashboard's address.
"""

import argparse
import itertools
import json
import math
import pathlib
import sys
import time

import dask

PYTHON = pathlib.Path(__file__).resolve().parent / "python"
sys.path.insert(0, str(PYTHON))
import fmpy_cosim  # noqa: E402
import sweep_worker  # noqa: E402

ROOT = fmpy_cosim.ROOT
COLUMNS = ["max_err_pos_mm", "max_err_rot_deg", "reached_s", "kept", "max_penetration_after_settle_mm", "pass", "error"]
# What the workers import, in dependency order.
MODULES = [PYTHON / "fmpy_cosim.py", PYTHON / "sweep_worker.py"]


def load(sweep_file):
    """(sweep dict, base scenario path, combinations [[value per axis]])."""
    sweep_file = pathlib.Path(sweep_file)
    sw = json.loads(sweep_file.read_text())
    base = (sweep_file.parent / sw["base"]).resolve()
    combos = [list(c) for c in itertools.product(*[a["values"] for a in sw["vary"]])]
    return sw, base, combos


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


class Progress:
    """`sweep: k/n runs, t s, r runs/s` on stderr, rewritten in place on a terminal."""

    def __init__(self, total, out):
        self.total, self.out, self.start, self.done = total, out, time.perf_counter(), 0
        self.tty = out.isatty()

    def step(self):
        self.done += 1
        t = time.perf_counter() - self.start
        line = f"sweep: {self.done}/{self.total} runs, {t:.1f} s, {self.done / t:.2f} runs/s"
        if self.tty:
            print("\r" + line, end="\n" if self.done == self.total else "", file=self.out, flush=True)
        elif self.done == self.total or self.done % max(1, self.total // 20) == 0:
            print(line, file=self.out, flush=True)


def on_cluster(client, base, axes, combos, stop, fmu_dir, log, remote_scheduler=False):
    """The metrics of every combination, computed on the client's cluster; a
    `remote_scheduler` (another process) gets the modules too: it unpickles the task graph,
    whose functions and arguments name them."""
    workers = client.scheduler_info()["workers"]
    threads = sum(w["nthreads"] for w in workers.values())
    print(f"dask: {client.scheduler.address}, {len(workers)} workers, {threads} threads; dashboard {client.dashboard_link}", file=log)
    # To the workers only (a worker plugin reaches those that join later too): Client.upload_file
    # would load them into the scheduler as well, which with --cluster runs in this process and
    # would replace the modules this process imported.
    from dask.distributed import UploadFile
    from distributed.diagnostics.plugin import SchedulerUploadFile

    for m in MODULES:
        client.register_plugin(UploadFile(str(m)), name=f"teleop-upload-{m.name}")
        if remote_scheduler:
            client.register_plugin(SchedulerUploadFile(str(m)), name=f"teleop-upload-scheduler-{m.name}")
    s = fmpy_cosim.Scenario(base)
    names = sorted({c["fmu"] for c in s.system_spec["components"]})
    fmus = client.scatter(sweep_worker.ShippedFmus(fmu_dir, names), broadcast=True)
    futures = [client.submit(sweep_worker.run_one, s, axes, c, stop, fmus, pure=False) for c in combos]
    index = {f.key: k for k, f in enumerate(futures)}
    results = [None] * len(futures)
    progress = Progress(len(futures), log)
    from dask.distributed import as_completed

    for f in as_completed(futures):
        results[index[f.key]] = f.result()
        progress.step()
    return results


def locally(base, axes, combos, stop, fmu_dir, scheduler, log):
    """The metrics of every combination on one of dask's local schedulers."""
    from dask.diagnostics import ProgressBar

    s = fmpy_cosim.Scenario(base)
    jobs = [dask.delayed(sweep_worker.run_one, pure=False)(s, axes, c, stop, str(fmu_dir)) for c in combos]
    with ProgressBar(out=log):
        return list(dask.compute(*jobs, scheduler=scheduler))


def sweep(sweep_file, scheduler="processes", stop=None, fmu_dir=ROOT / "dist", client=None, log=None):
    """(header, rows of cells, raw metrics) of every combination, computed by dask: on
    `client`'s cluster if given, else on `scheduler` (a local scheduler's name, or the
    tcp:// address of a cluster's scheduler). Progress goes to `log` (default stderr)."""
    log = sys.stderr if log is None else log
    sw, base, combos = load(sweep_file)
    axes = [a["name"] for a in sw["vary"]]
    stop = sw.get("stop_time") if stop is None else stop
    if client is not None:
        results = on_cluster(client, base, axes, combos, stop, fmu_dir, log)
    elif scheduler.startswith("tcp://"):
        from dask.distributed import Client

        with Client(scheduler) as c:
            results = on_cluster(c, base, axes, combos, stop, fmu_dir, log, remote_scheduler=True)
    else:
        results = locally(base, axes, combos, stop, fmu_dir, scheduler, log)
    rows = [[json.dumps(v) for v in c] + cells(m) for c, m in zip(combos, results)]
    return axes + COLUMNS, rows, list(results)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("sweep")
    p.add_argument("--scheduler", default="processes", help="processes, threads, synchronous or tcp://host:port")
    p.add_argument("--cluster", type=int, metavar="N", help="start a dask.distributed cluster of N local worker processes (one thread each) for the sweep")
    p.add_argument("--stop", type=float, help="override the sweep's stop time, s")
    p.add_argument("--fmu-dir", default=str(ROOT / "dist"))
    p.add_argument("--out", help="CSV file (default out/<name>_dask.csv)")
    a = p.parse_args()
    start = time.perf_counter()
    if a.cluster is not None:
        if a.cluster < 1:
            p.error("--cluster takes a number of workers >= 1")
        from dask.distributed import Client, LocalCluster

        with LocalCluster(n_workers=a.cluster, threads_per_worker=1, processes=True) as cluster, Client(cluster) as client:
            header, rows, _ = sweep(a.sweep, stop=a.stop, fmu_dir=a.fmu_dir, client=client)
    else:
        header, rows, _ = sweep(a.sweep, a.scheduler, a.stop, a.fmu_dir)
    wall = time.perf_counter() - start
    width = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    print("  ".join(h.ljust(w) for h, w in zip(header, width)).rstrip())
    print("  ".join("-" * w for w in width))
    for r in rows:
        print("  ".join(c.ljust(w) for c, w in zip(r, width)).rstrip())
    name = json.loads(pathlib.Path(a.sweep).read_text())["name"]
    out = pathlib.Path(a.out or ROOT / "out" / f"{name}_dask.csv")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(",".join(r) for r in [header] + rows) + "\n")
    print(f"wrote {out}; {len(rows)} runs in {wall:.1f} s", file=sys.stderr)


if __name__ == "__main__":
    main()
