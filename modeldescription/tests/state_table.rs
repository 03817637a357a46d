//! The table of allowed calls against the one in the FMI 2.0 standard (section 4.2.4, typed
//! from the standard's co-simulation state table).

use modeldescription::{Call, State};

const STATES: [State; 9] = [
    State::Instantiated,
    State::InitializationMode,
    State::StepComplete,
    State::StepInProgress,
    State::StepFailed,
    State::StepCanceled,
    State::Terminated,
    State::Error,
    State::Fatal,
];

/// Columns: instantiated, initializationMode, stepComplete, stepInProgress, stepFailed,
/// stepCanceled, terminated, error, fatal.
const STANDARD: &[(Call, &str)] = &[
    (Call::SetDebugLogging, "xxxxxxxx-"),
    (Call::FreeInstance, "xxx-xxxx-"),
    (Call::SetupExperiment, "x--------"),
    (Call::EnterInitializationMode, "x--------"),
    (Call::ExitInitializationMode, "-x-------"),
    (Call::Terminate, "--x-x----"),
    (Call::Reset, "xxx-xxxx-"),
    (Call::GetReal, "-xx-xxxx-"),
    (Call::GetInteger, "-xx-xxxx-"),
    (Call::GetBoolean, "-xx-xxxx-"),
    (Call::GetString, "-xx-xxxx-"),
    (Call::SetReal, "xxx------"),
    (Call::SetInteger, "xxx------"),
    (Call::SetBoolean, "xxx------"),
    (Call::SetString, "xxx------"),
    (Call::GetFMUstate, "xxx-xxxx-"),
    (Call::SetFMUstate, "xxx-xxxx-"),
    (Call::FreeFMUstate, "xxx-xxxx-"),
    (Call::SerializedFMUstateSize, "xxx-xxxx-"),
    (Call::SerializeFMUstate, "xxx-xxxx-"),
    (Call::DeSerializeFMUstate, "xxx-xxxx-"),
    (Call::GetDirectionalDerivative, "-xx-xxxx-"),
    (Call::SetRealInputDerivatives, "xxx------"),
    (Call::GetRealOutputDerivatives, "--x-xxxx-"),
    (Call::DoStep, "--x------"),
    (Call::CancelStep, "---x-----"),
    (Call::GetStatus, "--xxx-x--"),
    (Call::GetRealStatus, "--xxx-x--"),
    (Call::GetIntegerStatus, "--xxx-x--"),
    (Call::GetBooleanStatus, "--xxx-x--"),
    (Call::GetStringStatus, "--xxx-x--"),
];

#[test]
fn allowed_calls_match_the_standard() {
    assert_eq!(STANDARD.len(), 31, "every instance function of the co-simulation API");
    for &(call, row) in STANDARD {
        for (state, mark) in STATES.iter().zip(row.chars()) {
            // The one deliberate deviation: memory can always be given back.
            let want = mark == 'x' || call == Call::FreeInstance;
            assert_eq!(call.allows(*state), want, "{} in {state:?}", call.name());
            if !want {
                let msg = call.refusal(*state);
                assert!(msg.starts_with(&format!("{}: not allowed in state {state:?} (", call.name())), "{msg}");
            }
        }
    }
}

#[test]
fn states_survive_their_byte_encoding() {
    for s in STATES {
        assert_eq!(State::from_u8(s as u8), Some(s));
    }
    assert_eq!(State::from_u8(0), None);
    assert_eq!(State::from_u8(10), None);
}
