//! The co-simulation state machine of FMI 2.0 (section 4.2.4) and its table of allowed calls.

/// The state of an instance.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum State {
    /// After `fmi2Instantiate` (and `fmi2Reset`).
    Instantiated = 1,
    /// Between `fmi2EnterInitializationMode` and `fmi2ExitInitializationMode`.
    InitializationMode = 2,
    /// Ready for `fmi2DoStep`.
    StepComplete = 3,
    /// During an asynchronous step; never observed here (`fmi2DoStep` is synchronous).
    StepInProgress = 4,
    /// The last step was discarded.
    StepFailed = 5,
    /// A step was canceled; never reached here (no asynchronous step to cancel).
    StepCanceled = 6,
    /// After `fmi2Terminate`.
    Terminated = 7,
    /// After an `fmi2Error` of the model: reset, restore a state or free.
    Error = 8,
    /// After a fatal error: only freeing is possible.
    Fatal = 9,
}

impl State {
    /// The state with this number (as saved in an FMU state).
    pub fn from_u8(b: u8) -> Option<State> {
        use State::*;
        [Instantiated, InitializationMode, StepComplete, StepInProgress, StepFailed]
            .into_iter()
            .chain([StepCanceled, Terminated, Error, Fatal])
            .find(|s| *s as u8 == b)
    }

    fn bit(self) -> u16 {
        1 << (self as u8)
    }
}

const INST: u16 = 1 << 1;
const INIT: u16 = 1 << 2;
const DONE: u16 = 1 << 3;
const PROG: u16 = 1 << 4;
const FAIL: u16 = 1 << 5;
const CANC: u16 = 1 << 6;
const TERM: u16 = 1 << 7;
const ERR: u16 = 1 << 8;

/// Every instance function of the co-simulation API, with the states it is allowed in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(missing_docs)]
pub enum Call {
    SetDebugLogging,
    FreeInstance,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    GetReal,
    GetInteger,
    GetBoolean,
    GetString,
    SetReal,
    SetInteger,
    SetBoolean,
    SetString,
    GetFMUstate,
    SetFMUstate,
    FreeFMUstate,
    SerializedFMUstateSize,
    SerializeFMUstate,
    DeSerializeFMUstate,
    GetDirectionalDerivative,
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
    GetRealStatus,
    GetIntegerStatus,
    GetBooleanStatus,
    GetStringStatus,
}

impl Call {
    /// The C name, e.g. `fmi2DoStep`.
    pub fn name(self) -> &'static str {
        use Call::*;
        match self {
            SetDebugLogging => "fmi2SetDebugLogging",
            FreeInstance => "fmi2FreeInstance",
            SetupExperiment => "fmi2SetupExperiment",
            EnterInitializationMode => "fmi2EnterInitializationMode",
            ExitInitializationMode => "fmi2ExitInitializationMode",
            Terminate => "fmi2Terminate",
            Reset => "fmi2Reset",
            GetReal => "fmi2GetReal",
            GetInteger => "fmi2GetInteger",
            GetBoolean => "fmi2GetBoolean",
            GetString => "fmi2GetString",
            SetReal => "fmi2SetReal",
            SetInteger => "fmi2SetInteger",
            SetBoolean => "fmi2SetBoolean",
            SetString => "fmi2SetString",
            GetFMUstate => "fmi2GetFMUstate",
            SetFMUstate => "fmi2SetFMUstate",
            FreeFMUstate => "fmi2FreeFMUstate",
            SerializedFMUstateSize => "fmi2SerializedFMUstateSize",
            SerializeFMUstate => "fmi2SerializeFMUstate",
            DeSerializeFMUstate => "fmi2DeSerializeFMUstate",
            GetDirectionalDerivative => "fmi2GetDirectionalDerivative",
            SetRealInputDerivatives => "fmi2SetRealInputDerivatives",
            GetRealOutputDerivatives => "fmi2GetRealOutputDerivatives",
            DoStep => "fmi2DoStep",
            CancelStep => "fmi2CancelStep",
            GetStatus => "fmi2GetStatus",
            GetRealStatus => "fmi2GetRealStatus",
            GetIntegerStatus => "fmi2GetIntegerStatus",
            GetBooleanStatus => "fmi2GetBooleanStatus",
            GetStringStatus => "fmi2GetStringStatus",
        }
    }

    /// The states the standard's table allows this call in (as a bit set).
    fn allowed(self) -> u16 {
        use Call::*;
        let any_but_progress = INST | INIT | DONE | FAIL | CANC | TERM | ERR;
        match self {
            SetDebugLogging => any_but_progress | PROG,
            // The table has no fatal column for freeing; we free in every state (see `allows`).
            FreeInstance | Reset => any_but_progress,
            SetupExperiment | EnterInitializationMode => INST,
            ExitInitializationMode => INIT,
            Terminate => DONE | FAIL,
            GetReal | GetInteger | GetBoolean | GetString => INIT | DONE | FAIL | CANC | TERM | ERR,
            SetReal | SetInteger | SetBoolean | SetString => INST | INIT | DONE,
            GetFMUstate | SetFMUstate | FreeFMUstate => any_but_progress,
            SerializedFMUstateSize | SerializeFMUstate | DeSerializeFMUstate => any_but_progress,
            GetDirectionalDerivative => INIT | DONE | FAIL | CANC | TERM | ERR,
            SetRealInputDerivatives => INST | INIT | DONE,
            GetRealOutputDerivatives => DONE | FAIL | CANC | TERM | ERR,
            DoStep => DONE,
            CancelStep => PROG,
            GetStatus | GetRealStatus | GetIntegerStatus | GetBooleanStatus | GetStringStatus => {
                DONE | PROG | FAIL | TERM
            }
        }
    }

    /// Whether the call is allowed in `state`. `fmi2FreeInstance` is always allowed, so that
    /// an instance that failed fatally can still give its memory back.
    pub fn allows(self, state: State) -> bool {
        self == Call::FreeInstance || self.allowed() & state.bit() != 0
    }

    /// The log line explaining why the call is refused in `state`.
    pub fn refusal(self, state: State) -> String {
        format!("{}: not allowed in state {state:?} ({})", self.name(), self.advice(state))
    }

    fn advice(self, state: State) -> String {
        let allowed = self.allowed();
        match state {
            State::Instantiated if allowed & INIT != 0 => "call fmi2EnterInitializationMode first".into(),
            State::Instantiated => "call fmi2EnterInitializationMode/fmi2ExitInitializationMode first".into(),
            State::InitializationMode => "call fmi2ExitInitializationMode first".into(),
            State::StepComplete if self == Call::CancelStep => {
                "fmi2DoStep is synchronous in this FMU: no step is ever in progress".into()
            }
            State::StepComplete => "the instance is initialized; call fmi2Reset to start over".into(),
            State::StepFailed => "the last step failed: call fmi2SetFMUstate, fmi2Terminate or fmi2Reset".into(),
            State::Terminated => "the instance is terminated: call fmi2Reset or fmi2FreeInstance".into(),
            State::Error => "an earlier call failed: call fmi2Reset, fmi2SetFMUstate or fmi2FreeInstance".into(),
            State::Fatal => "a fatal error occurred: only fmi2FreeInstance is possible".into(),
            State::StepInProgress | State::StepCanceled => {
                let names: Vec<String> = [INST, INIT, DONE, PROG, FAIL, CANC, TERM, ERR]
                    .iter()
                    .filter(|b| allowed & **b != 0)
                    .filter_map(|b| State::from_u8(b.trailing_zeros() as u8))
                    .map(|s| format!("{s:?}"))
                    .collect();
                format!("allowed in: {}", names.join(", "))
            }
        }
    }
}
