"""Wall time of a scenario through the fmpy loop (fmpy_cosim.Cosim: FMU2Slave, the same
Jacobi order, every output recorded), median of several runs; prints JSON for
`teleop-cosim bench --fmpy`."""

import argparse
import json
import statistics
import time

import fmpy_cosim

p = argparse.ArgumentParser()
p.add_argument("--scenario", required=True)
p.add_argument("--runs", type=int, default=5)
p.add_argument("--fmu-dir", default=str(fmpy_cosim.ROOT / "dist"))
a = p.parse_args()
s = fmpy_cosim.Scenario(a.scenario)
cosim = fmpy_cosim.Cosim(s.system, a.fmu_dir)
walls = []
for _ in range(a.runs):
    t = time.perf_counter()
    cosim.run(s.start, s.stop, s.step, s.settings, s.init)
    walls.append(time.perf_counter() - t)
cosim.close()
print(json.dumps({"median": statistics.median(walls), "min": min(walls), "max": max(walls), "runs": walls}))
