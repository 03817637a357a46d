"""Fixtures for the fmpy-driven tests of the export layer's example FMU.

The FMU is built by `cargo xtask dist --examples` into `<target>/test-fmus/dahlquist.fmu`
(`<target>` is $CARGO_TARGET_DIR or `target/`). A missing FMU fails the tests, it does not
skip them.
"""

import os
import pathlib
from ctypes import CFUNCTYPE, POINTER, Structure, c_char_p, c_int, c_void_p, cast, pointer

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2StepFinishedTYPE,
)

ROOT = pathlib.Path(__file__).resolve().parents[2]


def built_fmu_path(name: str) -> pathlib.Path:
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    return target / "test-fmus" / f"{name}.fmu"


# The layer calls logger(env, instance, status, category, "%s", message). Declaring the
# logger with the format and its one argument as fixed parameters lets the tests see both
# (on x86-64 the fixed and the variadic calling conventions pass them alike).
LoggerTYPE = CFUNCTYPE(None, c_void_p, c_char_p, c_int, c_char_p, c_char_p, c_char_p)


class Callbacks(Structure):
    _fields_ = [
        ("logger", LoggerTYPE),
        ("allocateMemory", fmi2CallbackAllocateMemoryTYPE),
        ("freeMemory", fmi2CallbackFreeMemoryTYPE),
        ("stepFinished", fmi2StepFinishedTYPE),
        ("componentEnvironment", c_void_p),
    ]


class Log(list):
    """Entries (instance, status, category, format, message) of one instance."""

    def messages(self):
        return [m for (_, _, _, _, m) in self]

    def last(self):
        assert self, "nothing was logged"
        return self[-1][4]


class Harness:
    """Makes FMU2Slave instances of the extracted FMU with a recording logger."""

    def __init__(self, path: pathlib.Path, unzipdir: str):
        self.path = path
        self.unzipdir = unzipdir
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self._keep = []

    def slave(self, name: str, guid: str | None = None, logging_on: bool = False):
        log = Log()

        def record(env, instance, status, category, fmt, message):
            log.append((instance.decode(), status, category.decode(), fmt.decode(), message.decode()))

        cb = Callbacks()
        cb.logger = LoggerTYPE(record)
        view = cast(pointer(cb), POINTER(fmi2CallbackFunctions)).contents
        fmu = FMU2Slave(
            guid=self.md.guid if guid is None else guid,
            unzipDirectory=self.unzipdir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self._keep.append((cb, view, record))
        fmu.log = log
        self.last_log = log  # readable even when instantiation fails
        fmu.instantiate(callbacks=view, loggingOn=logging_on)
        return fmu

    def ready(self, name: str, start: float = 0.0, stop: float | None = None, **params):
        """An instance set up, with `params` set by name, and initialized."""
        fmu = self.slave(name)
        for k, v in params.items():
            fmu.setReal([self.vr[k]], [v])
        fmu.setupExperiment(startTime=start, stopTime=stop)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        return fmu


@pytest.fixture(scope="session")
def fmu_file() -> pathlib.Path:
    path = built_fmu_path("dahlquist")
    if not path.is_file():
        pytest.fail(f"{path} is missing: build it with `cargo xtask dist --examples`")
    return path


@pytest.fixture(scope="session")
def harness(fmu_file, tmp_path_factory) -> Harness:
    unzipdir = extract(str(fmu_file), unzipdir=str(tmp_path_factory.mktemp("dahlquist")))
    return Harness(fmu_file, unzipdir)
