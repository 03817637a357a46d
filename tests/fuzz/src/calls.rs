//! The vocabulary of an FMI call sequence: what the parent process generates (and shrinks), the
//! driver process executes, and the corpus files keep. Every argument an importer controls is
//! here, including the wrong ones (NULL arrays, foreign value references, a wrong GUID, states
//! edited and re-sealed).

use serde::{Deserialize, Serialize};

/// A Real argument, kept as text so that NaN and the infinities survive JSON and every finite
/// value round-trips exactly (Rust's shortest representation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct F(pub f64);

impl Serialize for F {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&format!("{:?}", self.0))
    }
}

impl<'de> Deserialize<'de> for F {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<F, D::Error> {
        let text = String::deserialize(d)?;
        text.parse().map(F).map_err(|_| serde::de::Error::custom(format!("`{text}` is not a Real")))
    }
}

/// Which variables a get/set names.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Var {
    /// The `k`-th variable of the call's type (modulo their count).
    Index(u16),
    /// By name (corpus files); a name the model lacks is an unknown reference.
    Name(String),
    /// A value reference as it comes, probably unknown to the model.
    Raw(u32),
}

/// What the GUID argument of `fmi2Instantiate` is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Guid {
    /// The model description's.
    Right,
    /// Another build's.
    Wrong,
    /// NULL.
    Null,
}

/// What the `fmuResourceLocation` argument is.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Resources {
    /// The unpacked FMU's `resources` folder as a file URI.
    Packaged,
    /// NULL.
    Null,
    /// This text.
    Text(String),
}

/// When a step starts.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Time {
    /// At the current communication point (what the standard requires).
    Current,
    /// The current point plus this.
    Offset(F),
    /// Exactly this.
    At(F),
}

/// An edit of a serialized state before it is read back.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Edit {
    /// Flip bit `bit % 8` of byte `at % len`.
    Flip {
        /// Byte.
        at: u32,
        /// Bit.
        bit: u8,
    },
    /// Write the 8 bytes of a Real at `at % len` (clipped at the end).
    Real {
        /// Byte.
        at: u32,
        /// The value.
        value: F,
    },
    /// Write the 4 bytes of an Integer at `at % len`.
    Integer {
        /// Byte.
        at: u32,
        /// The value.
        value: i32,
    },
    /// Keep only the first `len % (len + 1)` bytes.
    Truncate {
        /// Bytes kept.
        len: u32,
    },
}

/// One call to the FMU (or a short fixed group of calls, where an importer must make them
/// together: `Serialize` asks the size first).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Call {
    /// `fmi2Instantiate`; an earlier instance is freed first.
    Instantiate {
        /// GUID argument.
        guid: Guid,
        /// Resource location.
        resources: Resources,
        /// `fmuType` (1 co-simulation, 0 model exchange, anything else).
        fmu_type: i32,
        /// `loggingOn`.
        logging: bool,
        /// Passes an empty instance name.
        empty_name: bool,
    },
    /// `fmi2FreeInstance`.
    Free,
    /// `fmi2SetupExperiment`.
    Setup {
        /// Tolerance, if defined.
        tolerance: Option<F>,
        /// Start time.
        start: F,
        /// Stop time, if defined.
        stop: Option<F>,
    },
    /// `fmi2EnterInitializationMode`.
    EnterInit,
    /// `fmi2ExitInitializationMode`.
    ExitInit,
    /// `fmi2Terminate`.
    Terminate,
    /// `fmi2Reset`.
    Reset,
    /// `fmi2SetReal`.
    SetReal(Vec<Var>, Vec<F>),
    /// `fmi2SetInteger`.
    SetInteger(Vec<Var>, Vec<i32>),
    /// `fmi2SetBoolean`.
    SetBoolean(Vec<Var>, Vec<i32>),
    /// `fmi2SetString`.
    SetString(Vec<Var>, Vec<String>),
    /// `fmi2GetReal`.
    GetReal(Vec<Var>),
    /// `fmi2GetInteger`.
    GetInteger(Vec<Var>),
    /// `fmi2GetBoolean`.
    GetBoolean(Vec<Var>),
    /// `fmi2GetString`.
    GetString(Vec<Var>),
    /// A get or set (`which % 8`: get/set × Real/Integer/Boolean/String) with NULL arrays and a
    /// non-zero count.
    NullArrays {
        /// Which call.
        which: u8,
        /// The count passed.
        n: u32,
    },
    /// `fmi2DoStep`.
    DoStep {
        /// Its communication point.
        t: Time,
        /// Its step size.
        h: F,
    },
    /// `n` steps of the model's default step from the current point (the common case, cheap to
    /// shrink).
    Run {
        /// Steps.
        n: u16,
    },
    /// `fmi2GetFMUstate` into slot `slot % 4` (reused if present).
    GetState {
        /// Slot.
        slot: u8,
    },
    /// `fmi2SetFMUstate` from slot `slot % 4` (a NULL state if empty).
    SetState {
        /// Slot.
        slot: u8,
    },
    /// `fmi2FreeFMUstate` of slot `slot % 4`.
    FreeState {
        /// Slot.
        slot: u8,
    },
    /// `fmi2SerializedFMUstateSize` and `fmi2SerializeFMUstate` of slot `slot % 4` into the
    /// byte buffer.
    Serialize {
        /// Slot.
        slot: u8,
    },
    /// The byte buffer edited, re-sealed (its trailing FNV-1a 64 recomputed) if `reseal`, then
    /// `fmi2DeSerializeFMUstate` into slot `slot % 4`.
    Deserialize {
        /// Slot.
        slot: u8,
        /// The edits, in order.
        edits: Vec<Edit>,
        /// Recompute the checksum after editing, as a deliberate forger would.
        reseal: bool,
    },
    /// `fmi2GetStatus`/`GetRealStatus`/`GetIntegerStatus`/`GetBooleanStatus`/`GetStringStatus`
    /// (`which % 5`) of `kind`.
    Status {
        /// Which function.
        which: u8,
        /// The status kind.
        kind: i32,
    },
    /// `fmi2SetDebugLogging`.
    DebugLogging {
        /// On or off.
        on: bool,
        /// The categories named.
        categories: Vec<String>,
    },
    /// `fmi2CancelStep`.
    Cancel,
}

/// A whole case: the calls in order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Case {
    /// The model identifier it is for.
    pub fmu: String,
    /// The calls.
    pub calls: Vec<Call>,
}
