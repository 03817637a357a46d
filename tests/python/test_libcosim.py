"""libcosim (its C library through libcosimpy, the FMI Library inside) loads and steps every FMU
with a clean log, and runs each paper scenario from the SSP within the paper's bounds.

libcosim drops every FMI Enumeration variable, with a warning (it knows Real, Integer, Boolean
and String only), so the coded parameters of `dist/*.fmu` (`wall.shape`, `task`, ...) cannot
be set in it. `dist/integer-codes/` holds the same binaries under a description whose coded
variables are plain Integers; there libcosim logs no warning and no error. Its SSP has one SSD
per scenario with the parameters bound at each component: libcosim reads no system-level
binding and refuses a connection to a system connector.

libcosim logs through Boost.Log on the process's stdout, which `capfd` reads (stderr too).
"""

import json
import pathlib
import re
import xml.etree.ElementTree as ET
import zipfile

import pytest

import paper_bounds

ROOT = pathlib.Path(__file__).resolve().parents[2]
DIST = ROOT / "dist"
INTEGER = DIST / "integer-codes"
DATA = ROOT / "cosim" / "data"
PAPER = [DATA / p for p in json.loads((DATA / "paper.json").read_text())["scenarios"]]
SYSTEM = json.loads((DATA / "system.json").read_text())
NAMES = ["chula3", "master_arm", "operator", "teleop_controller"]
RUN_CAP = 3.0  # s of simulated time, as the fmpy SSP test (every bound is decided by then)
NS = 1_000_000_000
# A line Boost.Log writes at severity warning or above.
TROUBLE = re.compile(r"\[(warning|error|fatal)\]")


@pytest.fixture(scope="module", autouse=True)
def built():
    for p in [DIST / f"{n}.fmu" for n in NAMES] + [INTEGER / f"{n}.fmu" for n in NAMES] + [INTEGER / "teleop.ssp"]:
        if not p.is_file():
            pytest.fail(f"{p} is missing: build it with `cargo xtask dist`")


@pytest.fixture(scope="module")
def libcosim():
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.INFO)  # the FMI Library's own parse messages are info and up
    import libcosimpy.CosimExecution as ex
    import libcosimpy.CosimObserver as obs
    import libcosimpy.CosimSlave as slave
    import libcosimpy.CosimEnums as enums

    return ex, obs, slave, enums


def model_description(fmu):
    with zipfile.ZipFile(fmu) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


def enumeration_variables(fmu):
    return [v.get("name") for v in model_description(fmu).iter("ScalarVariable") if v.find("Enumeration") is not None]


def log_lines(capfd):
    out = capfd.readouterr()
    return (out.out + out.err).splitlines()


def load_and_step(libcosim, fmu, capfd):
    """Loads `fmu` alone in an execution, steps it 0.1 s, returns the log lines."""
    ex, _, slave, enums = libcosim
    capfd.readouterr()
    e = ex.CosimExecution.from_step_size(step_size=NS // 1000)
    k = e.add_local_slave(local_slave=slave.CosimLocalSlave(fmu_path=str(fmu), instance_name=fmu.stem))
    assert k == 0
    assert e.simulate_until(target_time=NS // 10)
    status = e.status()
    assert int(status.error_code) == enums.CosimErrorCode.SUCCESS.value and status.current_time == NS // 10
    del e
    return log_lines(capfd)


@pytest.mark.parametrize("name", NAMES)
def test_libcosim_loads_and_steps_the_integer_codes_fmu_with_no_warning_or_error(libcosim, capfd, name):
    log = load_and_step(libcosim, INTEGER / f"{name}.fmu", capfd)
    assert any("Loading 'linux64' binary" in line for line in log), log  # the log was captured
    assert [line for line in log if TROUBLE.search(line)] == []


@pytest.mark.parametrize("name", NAMES)
def test_libcosim_drops_exactly_the_enumerations_of_the_standard_fmu_and_reports_no_error(libcosim, capfd, name):
    fmu = DIST / f"{name}.fmu"
    log = load_and_step(libcosim, fmu, capfd)
    trouble = [line for line in log if TROUBLE.search(line)]
    assert [line for line in trouble if "[warning]" not in line] == []
    dropped = [m.group(1) for m in (re.search(r"variable with name (\S+) will be ignored", x) for x in trouble) if m]
    assert len(dropped) == len(trouble), trouble  # every warning is one dropped Enumeration
    # The FMI Library reads the description once for libcosim's model and once for the slave.
    assert sorted(set(dropped)) == sorted(enumeration_variables(fmu))
    assert dropped, "the standard FMU declares enumerations (else the integer-codes copy is pointless)"


@pytest.mark.parametrize("name", NAMES)
def test_the_integer_codes_fmu_is_the_same_fmu_with_its_enumerations_as_integers(name):
    a, b = DIST / f"{name}.fmu", INTEGER / f"{name}.fmu"
    with zipfile.ZipFile(a) as za, zipfile.ZipFile(b) as zb:
        assert za.namelist() == zb.namelist()
        for n in za.namelist():
            if n != "modelDescription.xml":
                assert za.read(n) == zb.read(n), n
    ma, mb = model_description(a), model_description(b)
    assert ma.get("guid") != mb.get("guid")  # a different description, which the binary accepts too
    assert ma.find("TypeDefinitions") is not None and mb.find("TypeDefinitions") is None
    va, vb = list(ma.iter("ScalarVariable")), list(mb.iter("ScalarVariable"))
    assert [v.attrib for v in va] == [v.attrib for v in vb]
    for x, y in zip(va, vb):
        (tx,), (ty,) = list(x), list(y)
        if tx.tag == "Enumeration":
            assert ty.tag == "Integer"
            assert {k: v for k, v in tx.attrib.items() if k != "declaredType"} == ty.attrib, x.get("name")
        else:
            assert (tx.tag, tx.attrib) == (ty.tag, ty.attrib)


@pytest.fixture(scope="module")
def ssp_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("integer-codes-ssp")
    with zipfile.ZipFile(INTEGER / "teleop.ssp") as z:
        z.extractall(d)
    return d


def test_the_ssp_has_a_system_per_scenario_and_the_default_as_system_structure(ssp_dir):
    ssds = sorted(p.name for p in ssp_dir.glob("*.ssd"))
    assert ssds == sorted(["SystemStructure.ssd"] + [f"{p.stem}.ssd" for p in PAPER])
    default = SYSTEM["parameter_sets"]["default"]
    body = (ssp_dir / "SystemStructure.ssd").read_text()
    assert body == (ssp_dir / f"{default}.ssd").read_text()


def coded_settings(path):
    """The scenario's settings of coded variables (Enumerations in `dist/*.fmu`), by component."""
    s = json.loads(path.read_text())
    fmus = {c["name"]: DIST / c["fmu"] for c in SYSTEM["components"]}
    layers = [json.loads((path.parent / inc).read_text())["parameters"] for inc in s.get("include", [])]
    out = {}
    for params in layers + [s["parameters"]]:
        for comp, vs in params.items():
            coded = enumeration_variables(fmus[comp])
            out.update({(comp, k): v for k, v in vs.items() if k in coded})
    return out


@pytest.mark.parametrize("path", PAPER, ids=[p.stem for p in PAPER])
def test_libcosim_runs_the_paper_scenario_from_the_ssp_within_the_papers_bounds(libcosim, capfd, ssp_dir, path):
    ex, obs, _, enums = libcosim
    s = json.loads(path.read_text())
    stop = min(s["stop_time"], RUN_CAP)
    capfd.readouterr()
    # No step given: the SSD's fixed-step annotation sets it.
    e = ex.CosimExecution.from_ssp_file(ssp_path=str(ssp_dir / f"{path.stem}.ssd"))
    index = {i.name.decode(): i.index for i in e.slave_infos()}
    vr = {c: {v.name.decode(): v.reference for v in e.slave_variables(k)} for c, k in index.items()}
    ctl = index["controller"]
    n = round(stop / s["step"]) + 10
    series = obs.CosimObserver.create_time_series(buffer_size=n)
    e.add_observer(observer=series)
    last = obs.CosimObserver.create_last_value()
    e.add_observer(observer=last)
    real = ["err.pos", "err.rot", "wall.penetration"]
    for name in real:
        series.start_time_series(ctl, vr["controller"][name], enums.CosimVariableType.REAL)
    series.start_time_series(ctl, vr["controller"]["status"], enums.CosimVariableType.INTEGER)
    assert e.simulate_until(target_time=round(stop * NS))
    assert int(e.status().error_code) == enums.CosimErrorCode.SUCCESS.value
    got = {name: series.time_series_real_samples(ctl, vr["controller"][name], from_step=0, sample_count=n) for name in real}
    status = series.time_series_integer_samples(ctl, vr["controller"]["status"], from_step=0, sample_count=n)
    t = [x / NS for x in got["err.pos"][0]]
    assert got["err.pos"][0] == got["wall.penetration"][0] == status[0]
    # The scenario's coded settings reached the FMUs (libcosim dropping one would leave its default).
    coded = coded_settings(path)
    assert coded, "every scenario sets the operator's task"
    for (comp, var), want in coded.items():
        assert last.last_integer_values(index[comp], [vr[comp][var]]) == [want], (comp, var)
    del e
    assert [line for line in log_lines(capfd) if TROUBLE.search(line)] == []
    paper_bounds.check(s, t, got["err.pos"][2], got["err.rot"][2], got["wall.penetration"][2], status[2], stop)
