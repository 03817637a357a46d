//! The serialized FMU state: versioned and self-checking, so a state from another build, a
//! truncated or a corrupted buffer is refused instead of trusted.
//!
//! Layout (little endian):
//! ```text
//! magic      8 bytes  "RSFMI2ST"
//! version    u32      FORMAT_VERSION
//! guid       u16 length + bytes (the GUID of the build that wrote it)
//! length     u64      bytes of payload
//! payload    state u8, time f64, startTime f64, stopTime (u8 defined + f64),
//!            tolerance (u8 defined + f64), lastSuccessfulTime f64, terminated u8,
//!            u32 count + every variable in value-reference order (type tag u8 + value:
//!            Real f64, Integer i32, Boolean u8, String u32 length + UTF-8),
//!            u32 length + the model's own bytes
//! checksum   u64      FNV-1a 64 of everything before it
//! ```

use crate::codec;
use crate::guid::fnv1a64;
use crate::model::Experiment;
use crate::state::State;
use crate::variable::{Value, VarType};

/// First bytes of every serialized state.
pub const MAGIC: &[u8; 8] = b"RSFMI2ST";
/// The layout version written and accepted.
pub const FORMAT_VERSION: u32 = 1;

/// What the layer itself keeps per instance besides the variables.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LayerState {
    /// The state machine's state.
    pub state: State,
    /// The current communication point.
    pub time: f64,
    /// What `fmi2SetupExperiment` recorded.
    pub experiment: Experiment,
    /// `fmi2LastSuccessfulTime`.
    pub last_successful_time: f64,
    /// `fmi2Terminated`: the model asked to end the simulation.
    pub terminated: bool,
}

impl LayerState {
    /// The layer state right after `fmi2Instantiate`.
    pub fn instantiated() -> Self {
        LayerState {
            state: State::Instantiated,
            time: 0.0,
            experiment: Experiment::default(),
            last_successful_time: 0.0,
            terminated: false,
        }
    }
}

/// A decoded state, borrowing the model's bytes from the buffer.
#[derive(Debug, PartialEq)]
pub struct Decoded<'a> {
    /// The layer's part.
    pub layer: LayerState,
    /// Every variable, in value-reference order.
    pub values: Vec<Value>,
    /// What the model's `save_state` wrote.
    pub model: &'a [u8],
}

fn opt(out: &mut Vec<u8>, x: Option<f64>) {
    out.push(x.is_some() as u8);
    out.extend_from_slice(&x.unwrap_or(0.0).to_le_bytes());
}

/// Serializes a state of the build with `guid`.
pub fn encode(guid: &str, layer: &LayerState, values: &[Value], model: &[u8]) -> Vec<u8> {
    let mut p = Vec::with_capacity(64 + 9 * values.len() + model.len());
    p.push(layer.state as u8);
    p.extend_from_slice(&layer.time.to_le_bytes());
    p.extend_from_slice(&layer.experiment.start_time.to_le_bytes());
    opt(&mut p, layer.experiment.stop_time);
    opt(&mut p, layer.experiment.tolerance);
    p.extend_from_slice(&layer.last_successful_time.to_le_bytes());
    p.push(layer.terminated as u8);
    p.extend_from_slice(&(values.len() as u32).to_le_bytes());
    for v in values {
        codec::put_value(&mut p, v);
    }
    p.extend_from_slice(&(model.len() as u32).to_le_bytes());
    p.extend_from_slice(model);

    let mut out = Vec::with_capacity(p.len() + 64);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(guid.len() as u16).to_le_bytes());
    out.extend_from_slice(guid.as_bytes());
    out.extend_from_slice(&(p.len() as u64).to_le_bytes());
    out.extend_from_slice(&p);
    let sum = fnv1a64(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    out
}

/// Reads a buffer front to back; every read is bounds-checked.
struct Reader<'a> {
    buf: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.buf.len());
        let end = end.ok_or_else(|| format!("truncated: {} bytes are missing", n))?;
        let s = &self.buf[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn array<const N: usize>(&mut self) -> Result<[u8; N], String> {
        Ok(self.take(N)?.try_into().expect("take returned N bytes"))
    }
    fn u8(&mut self) -> Result<u8, String> {
        Ok(self.array::<1>()?[0])
    }
    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.array()?))
    }
    fn f64(&mut self) -> Result<f64, String> {
        Ok(f64::from_le_bytes(self.array()?))
    }
    fn bool(&mut self) -> Result<bool, String> {
        match self.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            b => Err(format!("byte {b} is not a Boolean")),
        }
    }
    fn opt(&mut self) -> Result<Option<f64>, String> {
        let defined = self.bool()?;
        let x = self.f64()?;
        Ok(defined.then_some(x))
    }
}

/// Checks and decodes a buffer for the build with `guid`, whose variables have `types`.
pub fn decode<'a>(guid: &str, types: &[VarType], buf: &'a [u8]) -> Result<Decoded<'a>, String> {
    let mut r = Reader { buf, at: 0 };
    if r.take(MAGIC.len()).ok() != Some(&MAGIC[..]) {
        return Err("not a serialized FMU state of this layer (bad magic)".into());
    }
    let version = r.u32()?;
    let glen = u16::from_le_bytes(r.array()?) as usize;
    let theirs = r.take(glen)?;
    let plen = u64::from_le_bytes(r.array()?);
    let expected = (r.at as u64).checked_add(plen).and_then(|n| n.checked_add(8));
    if expected != Some(buf.len() as u64) {
        return Err(format!(
            "size mismatch: the header announces {} bytes, the buffer has {} (truncated or corrupted)",
            expected.map_or("too many".into(), |n| n.to_string()),
            buf.len()
        ));
    }
    let body = buf.len() - 8;
    let stored = u64::from_le_bytes(buf[body..].try_into().expect("8 bytes"));
    if fnv1a64(&buf[..body]) != stored {
        return Err("checksum mismatch: the state is corrupted".into());
    }
    if version != FORMAT_VERSION {
        return Err(format!("format version {version} is not supported (this build reads {FORMAT_VERSION})"));
    }
    if theirs != guid.as_bytes() {
        return Err(format!(
            "the state was saved by another build (GUID {}, this FMU is {guid})",
            String::from_utf8_lossy(theirs)
        ));
    }
    let state_byte = r.u8()?;
    let state = State::from_u8(state_byte).ok_or_else(|| format!("bad state byte {state_byte}"))?;
    let time = r.f64()?;
    let start_time = r.f64()?;
    let stop_time = r.opt()?;
    let tolerance = r.opt()?;
    let last_successful_time = r.f64()?;
    let terminated = r.bool()?;
    let experiment = Experiment { start_time, stop_time, tolerance };
    let layer = LayerState { state, time, experiment, last_successful_time, terminated };
    let n = r.u32()? as usize;
    if n != types.len() {
        return Err(format!("the state has {n} variables, this FMU has {}", types.len()));
    }
    let mut values = Vec::with_capacity(n);
    for (vr, ty) in types.iter().enumerate() {
        let tag = r.u8()?;
        if tag != codec::type_tag(*ty) {
            return Err(format!("vr {vr}: type tag {tag} does not match its type {ty:?}"));
        }
        let v = match ty {
            VarType::Real => Value::Real(r.f64()?),
            VarType::Integer => Value::Integer(i32::from_le_bytes(r.array()?)),
            VarType::Boolean => Value::Boolean(r.bool()?),
            VarType::String => {
                let len = r.u32()? as usize;
                let s = std::str::from_utf8(r.take(len)?).map_err(|e| format!("vr {vr}: {e}"))?;
                Value::String(s.to_owned())
            }
        };
        values.push(v);
    }
    let mlen = r.u32()? as usize;
    let model = r.take(mlen)?;
    if r.at != body {
        return Err(format!("{} unexpected bytes after the payload", body - r.at));
    }
    Ok(Decoded { layer, values, model })
}

#[cfg(test)]
mod tests {
    use super::*;

    const GUID: &str = "{00000000-0000-0000-0000-000000000001}";
    const TYPES: &[VarType] = &[VarType::Real, VarType::Integer, VarType::Boolean, VarType::String];

    fn sample() -> (LayerState, Vec<Value>) {
        let layer = LayerState {
            state: State::StepComplete,
            time: 1.25,
            experiment: Experiment { start_time: 0.5, stop_time: Some(3.0), tolerance: None },
            last_successful_time: 1.25,
            terminated: false,
        };
        let values = vec![Value::Real(-0.1), Value::Integer(-7), Value::Boolean(true), Value::String("é x".into())];
        (layer, values)
    }

    #[test]
    fn round_trip_gives_back_every_field() {
        let (layer, values) = sample();
        let buf = encode(GUID, &layer, &values, b"model bytes");
        let d = decode(GUID, TYPES, &buf).unwrap();
        assert_eq!(d, Decoded { layer, values, model: b"model bytes" });
    }

    #[test]
    fn every_single_bit_flip_is_refused() {
        let (layer, values) = sample();
        let buf = encode(GUID, &layer, &values, b"xyz");
        for i in 0..buf.len() {
            for bit in 0..8 {
                let mut bad = buf.clone();
                bad[i] ^= 1 << bit;
                assert!(decode(GUID, TYPES, &bad).is_err(), "byte {i} bit {bit} accepted");
            }
        }
    }

    #[test]
    fn truncation_other_guid_and_other_table_are_refused() {
        let (layer, values) = sample();
        let buf = encode(GUID, &layer, &values, b"");
        for n in 0..buf.len() {
            let e = decode(GUID, TYPES, &buf[..n]).unwrap_err();
            assert!(e.contains("truncated") || e.contains("size mismatch") || e.contains("magic"), "{n}: {e}");
        }
        let other = encode("{00000000-0000-0000-0000-000000000002}", &layer, &values, b"");
        assert!(decode(GUID, TYPES, &other).unwrap_err().contains("another build"));
        assert!(decode(GUID, &TYPES[..3], &buf).unwrap_err().contains("variables"));
        let swapped = [VarType::Integer, VarType::Real, VarType::Boolean, VarType::String];
        assert!(decode(GUID, &swapped, &buf).unwrap_err().contains("type tag"));
    }
}
