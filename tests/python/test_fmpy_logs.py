"""fmpy loads, validates and runs every FMU of `dist/` and `dist/integer-codes/` with a clean
log: `fmpy.validation.validate_fmu` finds no problem, and 0.1 s at 1 ms with the FMU's logging on gives
only `[OK]` messages, every FMI call answering OK."""

import pathlib

import fmpy
from fmpy.validation import validate_fmu
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
FMUS = [ROOT / "dist" / d / f"{n}.fmu" for d in ["", "integer-codes"]
        for n in ["chula3", "master_arm", "operator", "teleop_controller"]]


@pytest.mark.parametrize("fmu", FMUS, ids=[f"{p.parent.name}/{p.stem}" for p in FMUS])
def test_fmpy_validates_and_runs_the_fmu_with_only_ok_in_its_log(fmu, capfd):
    if not fmu.is_file():
        pytest.fail(f"{fmu} is missing: build it with `cargo xtask dist`")
    assert validate_fmu(str(fmu)) == []
    calls = []
    capfd.readouterr()
    r = fmpy.simulate_fmu(str(fmu), stop_time=0.1, step_size=1e-3, output_interval=1e-3, debug_logging=True,
                          fmi_call_logger=calls.append)
    out = capfd.readouterr()
    assert len(r) == 101
    messages = [line for line in (out.out + out.err).splitlines() if line.strip()]
    assert messages and any("fmi2Instantiate" in m for m in messages), "the FMU's log reached fmpy"
    assert [m for m in messages if not m.startswith("[OK] ")] == []
    answered = [c for c in calls if " -> " in c and not c.startswith("fmi2Instantiate(")]
    assert sum(c.startswith("fmi2DoStep(") for c in answered) == 100
    assert [c for c in answered if not c.endswith(" -> OK")] == []
