"""What every FMU in dist/ carries for the people importing it: documentation/index.html lists
every variable of its modelDescription.xml (read here by fmpy) with its causality, unit and
range, every enumeration type with its items, the closed loop as an inline SVG, its data
files and an fmpy example that runs; model.png is a PNG (read by Pillow).

The FMUs are built by `cargo xtask dist` into `dist/`; a missing FMU fails the tests.
"""

import html
import io
import math
import re
import subprocess
import sys
import zipfile
from html.parser import HTMLParser

import pytest
from fmpy import read_model_description
from PIL import Image

from conftest import ROOT

NAMES = ["teleop_controller", "master_arm", "chula3", "operator"]


def dist_fmu(name):
    path = ROOT / "dist" / f"{name}.fmu"
    if not path.is_file():
        pytest.fail(f"{path} is missing: build it with `cargo xtask dist`")
    return path


class Tables(HTMLParser):
    """Every table of a page as lists of rows of cell texts, and the text of each <code class=...>."""

    def __init__(self):
        super().__init__()
        self.tables, self.code, self._cell, self._class = [], {}, None, None

    def handle_starttag(self, tag, attrs):
        if tag == "table":
            self.tables.append([])
        elif tag == "tr":
            self.tables[-1].append([])
        elif tag in ("td", "th"):
            self._cell = ""
        elif tag == "code" and dict(attrs).get("class"):
            self._class = dict(attrs)["class"]
            self.code[self._class] = ""

    def handle_endtag(self, tag):
        if tag in ("td", "th"):
            self.tables[-1][-1].append(self._cell)
            self._cell = None
        elif tag == "code":
            self._class = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell += data
        if self._class is not None:
            self.code[self._class] += data


def page(name):
    with zipfile.ZipFile(dist_fmu(name)) as z:
        return z.read("documentation/index.html").decode(), z.namelist()


def parse(text):
    p = Tables()
    p.feed(text)
    return p


@pytest.mark.parametrize("name", NAMES)
def test_the_page_lists_every_variable_with_causality_unit_and_range(name):
    text, _ = page(name)
    md = read_model_description(str(dist_fmu(name)))
    variables = next(t for t in parse(text).tables if t and t[0][:4] == ["name", "vr", "type", "causality"])
    head, rows = variables[0], {r[0]: dict(zip(variables[0], r)) for r in variables[1:]}
    assert "min" in head and "max" in head and "unit" in head
    assert set(rows) == {v.name for v in md.modelVariables}
    for v in md.modelVariables:
        row = rows[v.name]
        assert row["causality"] == v.causality, v.name
        assert row["unit"] == (v.unit or (v.declaredType.unit if v.declaredType is not None else None) or ""), v.name
        for bound in ("min", "max"):
            want = getattr(v, bound)
            if want is None:
                assert row[bound] == "", (v.name, bound)
            else:
                assert math.isclose(float(row[bound]), float(want), rel_tol=1e-12), (v.name, bound)
        if v.type == "Enumeration":
            assert v.declaredType.name in row["type"], v.name


@pytest.mark.parametrize("name", NAMES)
def test_the_page_lists_the_enumerations_the_loop_the_data_files_and_the_icon_is_a_png(name):
    text, names = page(name)
    md = read_model_description(str(dist_fmu(name)))
    for t in md.typeDefinitions:
        at = text.index(f'id="type-{t.name}"')
        section = text[at:text.index("</table>", at)]
        for item in t.items:
            assert f"<td>{item.value}</td><td><code>{html.escape(item.name)}</code></td>" in section, (t.name, item.name)
    # The closed loop as inline SVG, this FMU's component in it, and its data files.
    svg = re.search(r"<svg .*?</svg>", text, re.S)
    assert svg is not None
    for component in ("operator", "master_arm", "controller", "chula3"):
        assert f">{component}</text>" in svg.group(0)
    for f in (n for n in names if n.startswith("resources/") and n.endswith(".json")):
        assert f"<code>{f}</code>" in text, f
    with zipfile.ZipFile(dist_fmu(name)) as z:
        png = z.read("model.png")
    image = Image.open(io.BytesIO(png))
    image.verify()
    image = Image.open(io.BytesIO(png))
    assert image.format == "PNG" and image.size == (64, 64)
    assert len(image.convert("RGB").getcolors(64 * 64)) >= 2, "not a blank tile"


@pytest.mark.parametrize("name", NAMES)
def test_the_pages_fmpy_example_runs(name, tmp_path):
    text, _ = page(name)
    code = parse(text).code["fmu-example"]
    (tmp_path / f"{name}.fmu").write_bytes(dist_fmu(name).read_bytes())
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1].startswith("(1.0"), r.stdout[-300:]
