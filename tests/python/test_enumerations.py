"""The coded variables of the four FMUs are FMI 2.0 enumerations: fmpy reads each one's
`TypeDefinitions` entry and its items, and they are the rows of the Rust `coded!` table they
come from, read here from the Rust sources themselves (not from the generator).

The FMUs are built by `cargo xtask dist` into `dist/`; a missing FMU fails the tests.
"""

import re

import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from conftest import ROOT

# Every coded variable of each FMU, the Rust enum whose table gives its items, and whether the
# variable's 0 means "none" (the shapes: 0 is no wall / no object, not a kind). The variables
# named with [k] stand for every fixture / object.
CODED = {
    "teleop_controller": {
        "orientation_mode": ("OrientationMode", False),
        "slave.feedforward": ("SlaveFeedForward", False),
        "force_feedback": ("FeedbackMode", False),
        "wall.shape": ("ShapeKind", True),
        "wall[k].shape": ("ShapeKind", True),
        "mode": ("Mode", False),
    },
    "master_arm": {"integrator": ("Integrator", False)},
    "chula3": {"integrator": ("Integrator", False), "env[k].shape": ("Primitive", True)},
    "operator": {"task": ("Task", False)},
}

# `coded! { ... enum Name { Variant = code, "name", "meaning"; ... } }` in the Rust sources.
ENUM = re.compile(r"coded!\s*\{.*?enum\s+(\w+)\s*\{(.*?)\n\s*\}\s*\n\}", re.S)
ROW = re.compile(r"(\w+)\s*=\s*(-?\d+)\s*,\s*\"([^\"]*)\"\s*,\s*\"((?:[^\"\\]|\\.)*)\"\s*;", re.S)


def rust_tables():
    tables = {}
    for path in list((ROOT / "teleop-core" / "src").rglob("*.rs")) + list((ROOT / "plant-fmus" / "src").rglob("*.rs")):
        for name, body in ENUM.findall(path.read_text()):
            rows = [(int(code), text, meaning) for _, code, text, meaning in ROW.findall(body)]
            assert rows, f"{path}: enum {name} has no rows"
            tables[name] = rows
    return tables


TABLES = rust_tables()


def dist_fmu(name):
    path = ROOT / "dist" / f"{name}.fmu"
    if not path.is_file():
        pytest.fail(f"{path} is missing: build it with `cargo xtask dist`")
    return path


def expected_type(fmu, variable):
    for pattern, want in CODED[fmu].items():
        if re.fullmatch(re.escape(pattern).replace(r"\[k\]", r"\[[0-9]+\]"), variable):
            return want
    return None


def test_the_sources_declare_the_tables_the_fmus_use():
    for fmu in CODED.values():
        for rust, _ in fmu.values():
            assert rust in TABLES, f"no coded! enum {rust} in the sources"
    assert [r[1] for r in TABLES["Mode"]] == ["disabled", "enabled", "clutched"]


@pytest.mark.parametrize("fmu", list(CODED))
def test_each_coded_variable_is_an_enumeration_with_the_rust_tables_items(fmu):
    md = read_model_description(str(dist_fmu(fmu)))
    types = {t.name: t for t in md.typeDefinitions}
    seen = set()
    for v in md.modelVariables:
        want = expected_type(fmu, v.name)
        if want is None:
            assert v.type != "Enumeration", f"{fmu}.{v.name} is an enumeration the contract does not list"
            continue
        rust, has_none = want
        seen.add(v.name)
        assert v.type == "Enumeration", f"{fmu}.{v.name} is {v.type}"
        assert v.declaredType is not None and v.declaredType.name == rust, f"{fmu}.{v.name}"
        rows = [(0, "none")] if has_none else []
        rows += [(code, name) for code, name, _ in TABLES[rust]]
        items = [(int(i.value), i.name) for i in types[rust].items]
        assert items == rows, f"{fmu}.{v.name}"
        meanings = [i.description for i in types[rust].items][1 if has_none else 0:]
        assert meanings == [m.replace('\\"', '"') for _, _, m in TABLES[rust]]
        if v.start is not None:
            assert int(v.start) in dict(items), f"{fmu}.{v.name} starts at {v.start}, not an item"
        if v.causality == "parameter":
            assert (int(v.min), int(v.max)) == (min(dict(items)), max(dict(items))), f"{fmu}.{v.name}"
    patterns = {re.sub(r"\[[0-9]+\]", "[k]", n) if "[" in n else n for n in seen}
    assert patterns == set(CODED[fmu]), f"{fmu}: expected enumerations not found"


@pytest.mark.parametrize("fmu", list(CODED))
def test_the_fmus_validate_with_their_type_definitions(fmu):
    assert validate_fmu(str(dist_fmu(fmu))) == []


def test_an_enumeration_is_set_and_read_as_an_integer_by_fmpy():
    # orientation_mode 1 (paper_zyz) through simulate_fmu's start values: the Integer C API.
    r = simulate_fmu(str(dist_fmu("teleop_controller")), stop_time=0.01, output_interval=1e-3,
                     start_values={"orientation_mode": 1, "wall.shape": 3}, output=["mode", "status"])
    assert r["time"][-1] == pytest.approx(0.01)
    assert set(r["mode"].tolist()) <= {code for code, _, _ in TABLES["Mode"]}


def test_the_interface_contract_lists_every_enumeration_with_its_items():
    text = (ROOT / "docs" / "interface.md").read_text()
    for rust in {t for fmu in CODED.values() for t, _ in fmu.values()}:
        line = next((l for l in text.splitlines() if l.startswith(f"- `{rust}`: ")), None)
        assert line is not None, f"docs/interface.md does not list {rust}"
        for code, name, _ in TABLES[rust]:
            assert f"{code} `{name}`" in line, (rust, name)
