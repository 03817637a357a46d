"""The export layer seen by fmpy: validation, the life cycle against the closed form, misuse
(every refusal an fmi2Error/fmi2Discard with a log line, the process surviving), FMU state,
reset, several instances, threads."""

import math
import threading

import pytest
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Discard, fmi2Error, fmi2LastSuccessfulTime, fmi2Terminated
from fmpy.validation import validate_fmu


def closed_form(x0, k, f, t):
    """x' = -k x + f with constant f."""
    return f / k + (x0 - f / k) * math.exp(-k * t)


def refused(fmu, call, *args, status=fmi2Error):
    """Runs a call that must be refused; returns the log line that explains it."""
    before = len(fmu.log)
    with pytest.raises(FMICallException) as e:
        call(*args)
    assert e.value.status == status
    assert len(fmu.log) > before, "a refusal must say why"
    assert all(fmt == "%s" for (_, _, _, fmt, _) in fmu.log), "the message is never the format"
    return fmu.log.last()


def test_the_fmu_validates(fmu_file):
    assert validate_fmu(str(fmu_file)) == []


def test_model_description_as_fmpy_reads_it(harness):
    md = harness.md
    assert md.fmiVersion == "2.0"
    assert md.variableNamingConvention == "structured"
    cs = md.coSimulation
    assert cs.canHandleVariableCommunicationStepSize
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert not cs.canBeInstantiatedOnlyOncePerProcess and not cs.needsExecutionTool
    deps = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.outputs}
    assert deps["der_x"] == ["u", "w[1]", "w[2]"]
    assert deps["x"] == []
    assert {u.variable.name for u in md.initialUnknowns} == {"x", "der_x", "mean_x", "steps", "status"}
    units = {u.name: u for u in md.unitDefinitions}
    mm = units["m"].displayUnits[0]
    assert (mm.name, mm.factor) == ("mm", 1000.0)


def test_full_life_cycle_follows_the_closed_form(harness):
    vr = harness.vr
    fmu = harness.ready("life", stop=1.0, k=2.0, x0=0.5)
    fmu.setReal([vr["u"]], [3.0])
    t, h = 0.0, 0.1
    for n in range(10):
        fmu.doStep(t, h)
        t = (n + 1) * h
        (x,) = fmu.getReal([vr["x"]])
        assert abs(x - closed_form(0.5, 2.0, 3.0, t)) < 1e-13
    assert fmu.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(1.0, abs=1e-15)
    assert fmu.getBooleanStatus(fmi2Terminated) is False
    assert fmu.getInteger([vr["steps"]]) == [10]
    assert fmu.getString([vr["status"]]) == [b"dahlquist ok (from resources)"]
    fmu.terminate()
    fmu.freeInstance()


def test_simulate_fmu_reaches_the_closed_form(fmu_file):
    result = simulate_fmu(str(fmu_file), output=["x"])
    assert result["time"][-1] == pytest.approx(10.0)
    assert result["x"][-1] == pytest.approx(math.exp(-10.0), rel=1e-12)


def test_calls_out_of_order_are_refused(harness):
    fmu = harness.slave("order")
    msg = refused(fmu, fmu.doStep, 0.0, 0.1)
    assert msg == ("fmi2DoStep: not allowed in state Instantiated "
                   "(call fmi2EnterInitializationMode/fmi2ExitInitializationMode first)")
    assert "not allowed in state Instantiated" in refused(fmu, fmu.exitInitializationMode)
    assert "not allowed in state Instantiated" in refused(fmu, fmu.getReal, [harness.vr["x"]])
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    assert "call fmi2ExitInitializationMode first" in refused(fmu, fmu.doStep, 0.0, 0.1)
    fmu.exitInitializationMode()
    assert "no step is ever in progress" in refused(fmu, fmu.cancelStep)
    fmu.doStep(0.0, 0.1)  # the instance survived every refusal
    fmu.terminate()
    assert "state Terminated" in refused(fmu, fmu.doStep, 0.1, 0.1)
    fmu.freeInstance()


def test_unknown_value_references_are_refused(harness):
    fmu = harness.ready("vr")
    assert "unknown value reference 999" in refused(fmu, fmu.getReal, [999])
    assert "unknown value reference 12345" in refused(fmu, fmu.setReal, [12345], [1.0])
    assert "of type Real, not Integer" in refused(fmu, fmu.getInteger, [harness.vr["x"]])
    fmu.freeInstance()


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_inputs_are_refused_and_the_old_value_kept(harness, bad):
    vr = harness.vr
    fmu = harness.ready("nan")
    fmu.setReal([vr["u"]], [0.25])
    msg = refused(fmu, fmu.setReal, [vr["u"]], [bad])
    assert "is not finite; the value stays Real(0.25)" in msg
    assert fmu.getReal([vr["u"]]) == [0.25]
    assert "is not finite" in refused(fmu, fmu.setReal, [vr["k"]], [bad])
    assert fmu.getReal([vr["k"]]) == [1.0]
    fmu.doStep(0.0, 0.1)
    fmu.freeInstance()


@pytest.mark.parametrize("h", [0.0, -0.1])
def test_zero_and_negative_step_sizes_are_refused(harness, h):
    fmu = harness.ready("h")
    assert refused(fmu, fmu.doStep, 0.0, h) == f"fmi2DoStep: communicationStepSize = {h:g} must be finite and > 0"
    fmu.doStep(0.0, 0.1)
    fmu.freeInstance()


def test_a_wrong_communication_point_is_refused_but_drift_is_not(harness):
    fmu = harness.ready("point")
    t = 0.0
    for _ in range(100):
        fmu.doStep(t, 0.1)
        t += 0.1  # accumulated: drifts from n * 0.1
    assert t != 10.0
    fmu.doStep(10.0, 0.1)  # the exact time is accepted too
    msg = refused(fmu, fmu.doStep, 10.5, 0.1)
    assert msg.startswith("fmi2DoStep: currentCommunicationPoint = 10.5 is not the instance's time 10.1")
    fmu.freeInstance()


def test_a_wrong_guid_gives_no_instance_and_a_log_line(harness):
    with pytest.raises(Exception, match="Failed to instantiate model"):
        harness.slave("guid", guid="{12345678-0000-0000-0000-000000000000}")
    msg = harness.last_log.last()
    assert msg.startswith("fmi2Instantiate: fmuGUID {12345678-0000-0000-0000-000000000000} does not match")
    assert harness.md.guid in msg


def test_a_step_past_stop_time_is_refused(harness):
    fmu = harness.ready("stop", stop=0.3)
    t = 0.0
    for _ in range(3):
        fmu.doStep(t, 0.1)
        t += 0.1
    assert "would pass stopTime = 0.3" in refused(fmu, fmu.doStep, t, 0.1)
    fmu.freeInstance()


def test_a_fixed_parameter_cannot_change_after_initialization(harness):
    fmu = harness.ready("fixed")
    msg = refused(fmu, fmu.setReal, [harness.vr["x0"]], [2.0])
    assert "only inputs and tunable parameters can be set after initialization" in msg
    fmu.setReal([harness.vr["k"]], [2.0])  # tunable
    assert "causality=output" in refused(fmu, fmu.setReal, [harness.vr["x"]], [2.0])
    fmu.freeInstance()


def test_a_failed_step_is_discarded_and_reported(harness):
    vr = harness.vr
    fmu = harness.ready("fail")
    fmu.doStep(0.0, 0.1)
    fmu.setInteger([vr["fault"]], [1])
    msg = refused(fmu, fmu.doStep, 0.1, 0.1, status=fmi2Discard)
    assert "discarded: fault = 1 asks to discard this step; state StepFailed" in msg
    assert fmu.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(0.1)
    assert fmu.getBooleanStatus(fmi2Terminated) is False
    assert "state StepFailed" in refused(fmu, fmu.doStep, 0.1, 0.1)
    fmu.terminate()
    fmu.freeInstance()


def outputs(fmu, vr):
    return fmu.getReal([vr["x"], vr["der_x"], vr["mean_x"], vr["time"]]) + fmu.getInteger([vr["steps"]])


def run(fmu, vr, t0, n, h=0.05):
    out = []
    for i in range(n):
        t = t0 + i * h
        fmu.setReal([vr["u"]], [math.sin(5 * t)])
        fmu.doStep(t, h)
        out.append(outputs(fmu, vr))
    return out


def test_get_and_set_fmu_state_gives_an_identical_continuation(harness):
    vr = harness.vr
    fmu = harness.ready("state", k=0.8)
    run(fmu, vr, 0.0, 10)
    state = fmu.getFMUstate()
    first = run(fmu, vr, 0.5, 10)
    fmu.setFMUstate(state)
    assert run(fmu, vr, 0.5, 10) == first
    fmu.freeFMUstate(state)
    fmu.freeInstance()


def test_serialized_state_round_trips_and_corruption_is_refused(harness):
    vr = harness.vr
    a = harness.ready("ser_a", k=0.8)
    run(a, vr, 0.0, 10)
    state = a.getFMUstate()
    blob = a.serializeFMUstate(state)
    reference = run(a, vr, 0.5, 10)

    b = harness.ready("ser_b", k=3.0)
    restored = b.deSerializeFMUstate(blob)
    assert b.serializeFMUstate(restored) == blob
    b.setFMUstate(restored)
    assert run(b, vr, 0.5, 10) == reference

    corrupted = bytearray(blob)
    corrupted[len(blob) // 2] ^= 0x01
    assert "checksum mismatch" in refused(b, b.deSerializeFMUstate, bytes(corrupted))
    assert "size mismatch" in refused(b, b.deSerializeFMUstate, blob[:-3])
    a.freeFMUstate(state)
    b.freeFMUstate(restored)
    a.freeInstance()
    b.freeInstance()


def test_reset_then_rerun_is_identical(harness):
    vr = harness.vr
    fmu = harness.ready("reset", k=1.7)
    first = run(fmu, vr, 0.0, 20)
    fmu.reset()
    assert "not allowed in state Instantiated" in refused(fmu, fmu.getReal, [vr["k"]])
    fmu.setReal([vr["k"]], [1.7])
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    assert run(fmu, vr, 0.0, 20) == first
    fmu.freeInstance()


def test_two_instances_with_different_parameters(harness):
    vr = harness.vr
    a = harness.ready("two_a", k=0.5)
    b = harness.ready("two_b", k=4.0)
    for n in range(20):
        a.doStep(n * 0.05, 0.05)
        b.doStep(n * 0.05, 0.05)
    assert a.getReal([vr["x"]])[0] == pytest.approx(math.exp(-0.5), rel=1e-13)
    assert b.getReal([vr["x"]])[0] == pytest.approx(math.exp(-4.0), rel=1e-13)
    a.freeInstance()
    b.freeInstance()


def test_an_instance_stepped_from_a_second_thread(harness):
    vr = harness.vr
    fmu = harness.ready("thread", k=2.0)
    result = {}

    def work():
        for n in range(20):
            fmu.doStep(n * 0.05, 0.05)
        result["x"] = fmu.getReal([vr["x"]])[0]

    worker = threading.Thread(target=work)
    worker.start()
    worker.join()
    assert result["x"] == pytest.approx(math.exp(-2.0), rel=1e-13)
    fmu.doStep(1.0, 0.05)  # and back on the creating thread
    fmu.freeInstance()
