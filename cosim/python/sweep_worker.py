"""One variation of a sweep, run wherever dask puts it: a worker of a dask.distributed cluster
(possibly on another machine, without this checkout), a local process or thread.

Everything a job needs travels with it: the scenario with the files it names already read
(fmpy_cosim.Scenario) and the FMUs, either as a folder both sides see or as their bytes
(ShippedFmus), which a cluster's workers receive once each. A process keeps its loaded, wired
system between jobs (as each thread of `teleop-cosim sweep` keeps its FMU instances): loading
and unpacking the four FMUs costs more than a short run.
"""

import contextlib
import copy
import hashlib
import json
import pathlib
import tempfile
import threading

import fmpy_cosim


class ShippedFmus:
    """The FMUs of a folder as bytes, for workers that cannot read the client's files."""

    def __init__(self, folder, names):
        self.files = {n: (pathlib.Path(folder) / n).read_bytes() for n in names}
        h = hashlib.sha256()
        for n in sorted(self.files):
            h.update(n.encode() + b"\0" + self.files[n])
        self.digest = h.hexdigest()


# Per process: the folders shipped FMUs were written to (by digest); per thread (the "threads"
# scheduler runs jobs side by side in one process): the loaded systems.
_folders = {}
_systems = {}
_lock = threading.Lock()


def _folder(fmus):
    if isinstance(fmus, (str, pathlib.Path)):
        return str(fmus)
    with _lock:
        if fmus.digest not in _folders:
            d = pathlib.Path(tempfile.mkdtemp(prefix=f"teleop_fmus_{fmus.digest[:12]}_"))
            for name, data in fmus.files.items():
                (d / name).write_bytes(data)
            _folders[fmus.digest] = str(d)
        return _folders[fmus.digest]


def _key(scenario, fmus):
    return (json.dumps(scenario.system_spec, sort_keys=True), _folder(fmus), threading.get_ident())


def _system(scenario, fmus):
    key = _key(scenario, fmus)
    if key not in _systems:
        _systems[key] = fmpy_cosim.Cosim(scenario.system_spec, key[1])
    return _systems[key]


def run_one(scenario, axes, values, stop, fmus):
    """The metrics of the scenario with `axes` (component.variable) set to `values`, as a dict
    (or {"error": why}: a failed variation is a row of the table, not the end of the sweep)."""
    scenario = copy.deepcopy(scenario)  # the threads scheduler hands every job the same object
    for name, v in zip(axes, values):
        comp, var = name.split(".", 1)
        new = fmpy_cosim.settings_of(comp, var, v)
        keys = {(c, n) for c, n, _ in new}
        scenario.settings = [x for x in scenario.settings if (x[0], x[1]) not in keys] + new
    if stop is not None:
        scenario.stop = stop
    try:
        names, rows = fmpy_cosim.run_scenario(scenario, cosim=_system(scenario, fmus))
        m = fmpy_cosim.metrics(scenario, names, rows)
        m["pass"] = m.get("tracking_pass", True) and m.get("boundary_pass", True)
        return m
    except Exception as e:
        # A failed run may leave its instances in any state: the next job loads afresh.
        failed = _systems.pop(_key(scenario, fmus), None)
        if failed is not None:
            with contextlib.suppress(Exception):  # the error to report is the run's
                failed.close()
        return {"error": str(e).replace(",", " ").replace("\n", " ")}
