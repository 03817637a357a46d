"""dist/teleop.ssp runs the paper: each scenario of cosim/data/paper.json is a parameter set
resources/<scenario>.ssv in the package, and fmpy.ssp.simulate_ssp with that set meets the
paper's section 7 bounds on the system's own outputs (`err.pos`, `err.rot`, `status`,
`wall.penetration`, the controller's).

fmpy's simulate_ssp does not apply the SSD's ParameterBindings itself: the set is read with
fmpy.ssp.ssd.read_ssv and passed as `parameter_set`, as a user does. The bounds are the
scenarios' own (`metrics`), as the paper-table tests of test_cosim.py read them; each run is
cut at RUN_CAP seconds of simulated time (the bounds hold from the settling time on, and every
boundary is reached and every fixture engaged before then) to keep the test short.
"""

import json
import pathlib
import xml.etree.ElementTree as ET
import zipfile

import pytest

import paper_bounds

ROOT = pathlib.Path(__file__).resolve().parents[2]
SSP = ROOT / "dist" / "teleop.ssp"
DATA = ROOT / "cosim" / "data"
PAPER = [DATA / p for p in json.loads((DATA / "paper.json").read_text())["scenarios"]]
SYSTEM = json.loads((DATA / "system.json").read_text())
RUN_CAP = 3.0
NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}


@pytest.fixture(scope="module", autouse=True)
def ssp():
    if not SSP.is_file():
        pytest.fail(f"{SSP} is missing: build it with `cargo xtask dist`")


def flat_parameters(path):
    """The scenario's parameters, includes first, arrays as name[i]: read here from the JSON."""
    s = json.loads(path.read_text())
    out = {}
    for inc in s.get("include", []):
        for comp, vs in json.loads((path.parent / inc).read_text())["parameters"].items():
            for k, v in vs.items():
                out.update(expand(comp, k, v))
    for comp, vs in s["parameters"].items():
        for k, v in vs.items():
            out.update(expand(comp, k, v))
    return out


def expand(comp, name, v):
    if isinstance(v, list):
        return {f"{comp}.{name}[{i + 1}]": x for i, x in enumerate(v)}
    return {f"{comp}.{name}": v}


def test_every_paper_scenario_is_a_parameter_set_with_its_values_and_the_default_is_bound():
    from fmpy.ssp.ssd import read_ssd, read_ssv

    ssd = read_ssd(str(SSP), validate=True)
    bound = [b.source for b in ssd.system.parameterBindings]
    assert bound == [f"resources/{SYSTEM['parameter_sets']['default']}.ssv"]
    with zipfile.ZipFile(SSP) as z:
        sets = sorted(n for n in z.namelist() if n.endswith(".ssv"))
    assert sets == sorted(f"resources/{p.stem}.ssv" for p in PAPER)
    for p in PAPER:
        ps = read_ssv(str(SSP), resource=f"resources/{p.stem}.ssv", validate=True)
        got = {q.name: float(q.value) for q in ps.parameters}
        assert got == {k: float(v) for k, v in flat_parameters(p).items()}, p.stem
    # The general motions start the master off its wrist singularity (theta5 != 0), the bound
    # default among them.
    default = read_ssv(str(SSP), resource=bound[0])
    assert float(next(q.value for q in default.parameters if q.name == "master_arm.q0[5]")) != 0.0


def test_the_controllers_errors_and_status_are_the_systems_outputs():
    with zipfile.ZipFile(SSP) as z:
        root = ET.fromstring(z.read("SystemStructure.ssd"))
    system = root.find("ssd:System", NS)
    outs = [(c.get("name"), c.get("kind")) for c in system.findall("ssd:Connectors/ssd:Connector", NS)]
    assert outs == [("err.pos", "output"), ("err.rot", "output"), ("status", "output"), ("wall.penetration", "output")]
    ends = {(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
            for c in system.findall("ssd:Connections/ssd:Connection", NS)}
    for name, _ in outs:
        assert ("controller", name, None, name) in ends


@pytest.mark.parametrize("path", PAPER, ids=[p.stem for p in PAPER])
def test_the_ssp_runs_the_paper_scenario_within_the_papers_bounds(path):
    from fmpy.ssp.ssd import read_ssv
    from fmpy.ssp.simulation import simulate_ssp

    s = json.loads(path.read_text())
    params = read_ssv(str(SSP), resource=f"resources/{path.stem}.ssv")
    stop = min(s["stop_time"], RUN_CAP)
    r = simulate_ssp(str(SSP), stop_time=stop, step_size=s["step"], parameter_set=params)
    paper_bounds.check(s, r["time"], r["err.pos"], r["err.rot"], r["wall.penetration"], r["status"], stop)
