//! The codec of a model's own FMU-state bytes (what [`crate::Model::save_state`] writes): a
//! [`Writer`] that appends little-endian values and a [`Reader`] that checks every value it
//! gives back (length, finite Reals, exact flags, exact type tags), so a model never parses
//! bytes by hand.
//!
//! The bytes are a sequence of records, each opened by a header naming it: tag (u8 length +
//! UTF-8) and layout version (u16). The GUID does not cover these bytes (it hashes the
//! variable table only), so the header is what refuses a state whose record has another
//! layout, with a message naming the record. Bump a record's version whenever its fields
//! change.
//!
//! Values: f64 (8 bytes), u64 (8), i32 (4), bool (1 byte, 0 or 1), variables of a table
//! ([`Writer::variables`]: u32 count, then each as the layer's FMU state stores it, a type tag
//! and the value).

use crate::access::{read_value, write_value};
use crate::description::Description;
use crate::variable::{Value, VarType};

/// The identity of a record of model bytes: a name for messages and its layout version.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Record {
    /// What it holds, e.g. `"master arm state"`.
    pub tag: &'static str,
    /// Its layout: bumped whenever its fields change.
    pub version: u16,
}

/// Appends records to a model's bytes.
pub struct Writer<'a> {
    out: &'a mut Vec<u8>,
}

impl<'a> Writer<'a> {
    /// A writer appending to `out`, opening `record`.
    pub fn new(out: &'a mut Vec<u8>, record: Record) -> Writer<'a> {
        let mut w = Writer { out };
        w.record(record);
        w
    }

    /// Opens the next record (its header).
    pub fn record(&mut self, record: Record) -> &mut Self {
        let tag = record.tag.as_bytes();
        let len = u8::try_from(tag.len()).expect("a record tag is a short name");
        self.out.push(len);
        self.out.extend_from_slice(tag);
        self.out.extend_from_slice(&record.version.to_le_bytes());
        self
    }

    /// One f64.
    pub fn f64(&mut self, x: f64) -> &mut Self {
        self.out.extend_from_slice(&x.to_le_bytes());
        self
    }

    /// Each of `xs` as f64 (the reader knows the count).
    pub fn f64s(&mut self, xs: &[f64]) -> &mut Self {
        for &x in xs {
            self.f64(x);
        }
        self
    }

    /// One flag.
    pub fn bool(&mut self, b: bool) -> &mut Self {
        self.out.push(u8::from(b));
        self
    }

    /// One u64.
    pub fn u64(&mut self, x: u64) -> &mut Self {
        self.out.extend_from_slice(&x.to_le_bytes());
        self
    }

    /// One i32.
    pub fn i32(&mut self, x: i32) -> &mut Self {
        self.out.extend_from_slice(&x.to_le_bytes());
        self
    }

    /// One value with its type tag (the layer's FMU state stores variables so).
    pub fn value(&mut self, v: &Value) -> &mut Self {
        put_value(self.out, v);
        self
    }

    /// Every variable of `table`, read from `model` through the table's accessors, in
    /// value-reference order: a record of a model's own copy of its variables (e.g. the
    /// parameters in force) that needs no code per variable.
    pub fn variables<M: 'static>(&mut self, table: &Description<M>, model: &mut M) -> &mut Self {
        let n = u32::try_from(table.variables.len()).expect("a table of fewer than 2^32 variables");
        self.out.extend_from_slice(&n.to_le_bytes());
        for vr in 0..n {
            put_value(self.out, &read_value(table.access(vr), model));
        }
        self
    }
}

/// The type tag of each [`VarType`] in serialized values.
pub(crate) fn type_tag(ty: VarType) -> u8 {
    match ty {
        VarType::Real => 0,
        VarType::Integer => 1,
        VarType::Boolean => 2,
        VarType::String => 3,
    }
}

/// Appends `v` with its type tag: Real f64, Integer i32, Boolean u8, String u32 length + UTF-8.
pub fn put_value(out: &mut Vec<u8>, v: &Value) {
    out.push(type_tag(v.var_type()));
    match v {
        Value::Real(x) => out.extend_from_slice(&x.to_le_bytes()),
        Value::Integer(i) => out.extend_from_slice(&i.to_le_bytes()),
        Value::Boolean(b) => out.push(u8::from(*b)),
        Value::String(s) => {
            let len = u32::try_from(s.len()).expect("a string shorter than 4 GiB");
            out.extend_from_slice(&len.to_le_bytes());
            out.extend_from_slice(s.as_bytes());
        }
    }
}

/// Reads records front to back; every read is checked, and every error names the record and
/// the value.
pub struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
    record: &'static str,
}

impl<'a> Reader<'a> {
    /// A reader of `bytes`, which must open with `record`.
    pub fn new(bytes: &'a [u8], record: Record) -> Result<Reader<'a>, String> {
        let mut r = Reader { bytes, at: 0, record: record.tag };
        r.record(record)?;
        Ok(r)
    }

    fn fail<T>(&self, what: &str, why: impl std::fmt::Display) -> Result<T, String> {
        Err(format!("{}: {what} {why}", self.record))
    }

    fn take(&mut self, what: &str, n: usize) -> Result<&'a [u8], String> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len());
        let Some(end) = end else {
            return self.fail(what, format_args!("is truncated ({} of {n} bytes left)", self.bytes.len() - self.at));
        };
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }

    fn array<const N: usize>(&mut self, what: &str) -> Result<[u8; N], String> {
        Ok(self.take(what, N)?.try_into().expect("take gave N bytes"))
    }

    /// The header of the next record, which must be `record` (tag and version).
    pub fn record(&mut self, record: Record) -> Result<(), String> {
        self.record = record.tag;
        let header = |r: &mut Self| -> Result<(&'a [u8], u16), String> {
            let len = r.array::<1>("header")?[0] as usize;
            let tag = r.take("header", len)?;
            Ok((tag, u16::from_le_bytes(r.array("header")?)))
        };
        let (tag, version) = header(self)?;
        if tag != record.tag.as_bytes() || version != record.version {
            return Err(format!(
                "{}: the state holds record `{}` version {version}, this build reads version {} \
                 (a state of another layout)",
                record.tag,
                String::from_utf8_lossy(tag),
                record.version
            ));
        }
        Ok(())
    }

    /// One finite f64.
    pub fn f64(&mut self, what: &str) -> Result<f64, String> {
        let x = self.any_f64(what)?;
        if !x.is_finite() {
            return self.fail(what, format_args!("= {x} is not finite"));
        }
        Ok(x)
    }

    /// One f64, finite or not (for values that may legitimately be infinite or NaN).
    pub fn any_f64(&mut self, what: &str) -> Result<f64, String> {
        Ok(f64::from_le_bytes(self.array(what)?))
    }

    /// `N` finite f64s.
    pub fn f64s<const N: usize>(&mut self, what: &str) -> Result<[f64; N], String> {
        let mut xs = [0.0; N];
        self.f64s_into(what, &mut xs)?;
        Ok(xs)
    }

    /// `into.len()` finite f64s into `into` (left as it was on an error).
    pub fn f64s_into(&mut self, what: &str, into: &mut [f64]) -> Result<(), String> {
        let bytes = self.take(what, 8 * into.len())?;
        let x = |i: usize| f64::from_le_bytes(bytes[8 * i..8 * i + 8].try_into().expect("8 bytes"));
        if let Some(i) = (0..into.len()).find(|&i| !x(i).is_finite()) {
            return self.fail(what, format_args!("value {} = {} is not finite", i + 1, x(i)));
        }
        for (i, v) in into.iter_mut().enumerate() {
            *v = x(i);
        }
        Ok(())
    }

    /// One flag: the byte 0 or 1, nothing else.
    pub fn bool(&mut self, what: &str) -> Result<bool, String> {
        match self.array::<1>(what)?[0] {
            0 => Ok(false),
            1 => Ok(true),
            b => self.fail(what, format_args!("byte {b} is not a flag (0 or 1)")),
        }
    }

    /// One u64.
    pub fn u64(&mut self, what: &str) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.array(what)?))
    }

    /// One i32.
    pub fn i32(&mut self, what: &str) -> Result<i32, String> {
        Ok(i32::from_le_bytes(self.array(what)?))
    }

    /// One value with its type tag, which must be `ty` (the value itself is not checked:
    /// a Real may be non-finite).
    pub fn value(&mut self, what: &str, ty: VarType) -> Result<Value, String> {
        let tag = self.array::<1>(what)?[0];
        if tag != type_tag(ty) {
            return self.fail(what, format_args!("has type tag {tag}, not that of its type {ty:?}"));
        }
        Ok(match ty {
            VarType::Real => Value::Real(self.any_f64(what)?),
            VarType::Integer => Value::Integer(self.i32(what)?),
            VarType::Boolean => Value::Boolean(self.bool(what)?),
            VarType::String => {
                let len = u32::from_le_bytes(self.array(what)?) as usize;
                match std::str::from_utf8(self.take(what, len)?) {
                    Ok(s) => Value::String(s.to_owned()),
                    Err(e) => return self.fail(what, e),
                }
            }
        })
    }

    /// What [`Writer::variables`] wrote, into `model`: the same count, each value of its
    /// variable's type and passing the check `fmi2Set*` makes (finite, min/max). On an error
    /// `model` may be partly written: read into a scratch copy.
    pub fn variables<M: 'static>(&mut self, table: &Description<M>, model: &mut M) -> Result<(), String> {
        let n = u32::from_le_bytes(self.array("variable count")?) as usize;
        if n != table.variables.len() {
            return self.fail("variable count", format_args!("{n} is not this build's {}", table.variables.len()));
        }
        for var in &table.variables {
            let v = self.value(&format!("`{}`", var.name), var.var_type)?;
            table.check_value(&var.name, &v).map_err(|e| format!("{}: {e}", self.record))?;
            let written = write_value(table.access(var.value_reference), model, &v);
            debug_assert!(written, "value() checked the type");
        }
        Ok(())
    }

    /// The end: no bytes may be left over.
    pub fn finish(self) -> Result<(), String> {
        match self.bytes.len() - self.at {
            0 => Ok(()),
            n => Err(format!("{}: {n} bytes left over after the last value", self.record)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const R: Record = Record { tag: "test state", version: 3 };
    const S: Record = Record { tag: "second", version: 1 };

    fn sample() -> Vec<u8> {
        let mut out = Vec::new();
        Writer::new(&mut out, R).f64(-1.5).f64s(&[0.25, 1e300]).bool(true).bool(false).u64(u64::MAX).i32(-7);
        Writer::new(&mut out, S).f64(f64::INFINITY).value(&Value::String("é".into()));
        out
    }

    #[test]
    fn every_type_round_trips_bit_for_bit() {
        let bytes = sample();
        let mut r = Reader::new(&bytes, R).unwrap();
        assert_eq!(r.f64("a").unwrap().to_bits(), (-1.5f64).to_bits());
        assert_eq!(r.f64s::<2>("b").unwrap(), [0.25, 1e300]);
        assert_eq!((r.bool("c").unwrap(), r.bool("d").unwrap()), (true, false));
        assert_eq!(r.u64("e").unwrap(), u64::MAX);
        assert_eq!(r.i32("f").unwrap(), -7);
        r.record(S).unwrap();
        assert_eq!(r.any_f64("g").unwrap(), f64::INFINITY);
        assert_eq!(r.value("h", VarType::String).unwrap(), Value::String("é".into()));
        r.finish().unwrap();
        // Sizes: header 1 + 10 + 2, then 8 + 16 + 1 + 1 + 8 + 4; header 1 + 6 + 2, 8 + 1 + 4 + 2.
        assert_eq!(bytes.len(), 13 + 38 + 9 + 15);
    }

    #[test]
    fn every_truncation_is_refused_naming_the_record() {
        let bytes = sample();
        for n in 0..bytes.len() {
            let read = |b: &[u8]| -> Result<(), String> {
                let mut r = Reader::new(b, R)?;
                r.f64("a")?;
                r.f64s::<2>("b")?;
                r.bool("c")?;
                r.bool("d")?;
                r.u64("e")?;
                r.i32("f")?;
                r.record(S)?;
                r.any_f64("g")?;
                r.value("h", VarType::String)?;
                r.finish()
            };
            let e = read(&bytes[..n]).unwrap_err();
            assert!(
                e.contains("truncated") && (e.starts_with("test state: ") || e.starts_with("second: ")),
                "{n}: {e}"
            );
        }
    }

    #[test]
    fn trailing_bytes_are_refused() {
        let mut out = Vec::new();
        Writer::new(&mut out, R).f64(1.0).u64(0);
        let mut r = Reader::new(&out, R).unwrap();
        assert_eq!(r.f64("x").unwrap(), 1.0);
        assert_eq!(r.finish().unwrap_err(), "test state: 8 bytes left over after the last value");
    }

    #[test]
    fn non_finite_values_are_refused_where_asked() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut out = Vec::new();
            Writer::new(&mut out, R).f64(bad).f64s(&[1.0, bad, 2.0]);
            let mut r = Reader::new(&out, R).unwrap();
            assert!(r.f64("x").unwrap_err().starts_with("test state: x = "), "{bad}");
            let mut into = [9.0; 3];
            let e = r.f64s_into("q", &mut into).unwrap_err();
            assert!(e.starts_with("test state: q value 2 = ") && e.ends_with("is not finite"), "{e}");
            assert_eq!(into, [9.0; 3], "a refused array changes nothing");
            let mut r = Reader::new(&out, R).unwrap();
            assert_eq!(r.any_f64("x").unwrap().to_bits(), bad.to_bits());
        }
    }

    #[test]
    fn a_flag_is_exactly_zero_or_one() {
        for b in [2u8, 255] {
            let mut out = Vec::new();
            Writer::new(&mut out, R);
            out.push(b);
            let e = Reader::new(&out, R).unwrap().bool("started").unwrap_err();
            assert_eq!(e, format!("test state: started byte {b} is not a flag (0 or 1)"));
        }
    }

    #[test]
    fn a_record_of_another_tag_or_version_is_refused_naming_it() {
        let mut out = Vec::new();
        Writer::new(&mut out, Record { version: 2, ..R }).f64(1.0);
        let e = Reader::new(&out, R).err().unwrap();
        assert!(
            e.starts_with("test state: the state holds record `test state` version 2, this build reads version 3"),
            "{e}"
        );
        let e = Reader::new(&out, S).err().unwrap();
        assert!(e.contains("record `test state` version 2"), "{e}");
        assert!(Reader::new(&[], R).err().unwrap().contains("truncated"));
    }

    struct P {
        k: f64,
        n: i32,
        on: bool,
    }

    fn table() -> Description<P> {
        let mut t = crate::Declarations::<P>::default();
        t.real("k", |p| &mut p.k).parameter().start(1.0).min(0.0).max(10.0);
        t.integer("n", |p| &mut p.n).parameter().start(2);
        t.boolean("on", |p| &mut p.on).parameter().start(false);
        let info = crate::ModelInfo {
            model_name: "p",
            model_identifier: "p",
            description: "",
            author: "",
            version: "1",
            default_experiment: crate::DefaultExperiment::fixed_step(1.0, 0.1),
            max_internal_steps: None,
        };
        Description::build(info, t).unwrap()
    }

    #[test]
    fn the_variables_of_a_table_round_trip_and_pass_its_checks() {
        let table = table();
        let save = |k: f64| {
            let mut out = Vec::new();
            Writer::new(&mut out, R).variables(&table, &mut P { k, n: -4, on: true });
            out
        };
        let mut p = P { k: 0.0, n: 0, on: false };
        let good = save(2.5);
        let mut r = Reader::new(&good, R).unwrap();
        r.variables(&table, &mut p).unwrap();
        r.finish().unwrap();
        assert_eq!((p.k, p.n, p.on), (2.5, -4, true));
        for (k, why) in [(11.0, "is above max = 10"), (f64::NAN, "is not finite")] {
            let e = Reader::new(&save(k), R).unwrap().variables(&table, &mut p).unwrap_err();
            assert!(e.starts_with("test state: value Real(") && e.contains("for `k`") && e.ends_with(why), "{e}");
        }
        // A table of other variables: refused by the count or a type tag.
        let mut fewer = crate::Declarations::<P>::default();
        fewer.real("k", |p| &mut p.k).parameter().start(1.0);
        let fewer = Description::build(table.info, fewer).unwrap();
        let e = Reader::new(&save(1.0), R).unwrap().variables(&fewer, &mut p).unwrap_err();
        assert_eq!(e, "test state: variable count 3 is not this build's 1");
    }

    #[test]
    fn a_value_of_another_type_is_refused() {
        let mut out = Vec::new();
        Writer::new(&mut out, R).value(&Value::Integer(3)).value(&Value::Boolean(true));
        let mut r = Reader::new(&out, R).unwrap();
        assert!(r.value("k", VarType::Real).unwrap_err().contains("type tag 1, not that of its type Real"));
        let mut r = Reader::new(&out, R).unwrap();
        assert_eq!(r.value("k", VarType::Integer).unwrap(), Value::Integer(3));
        assert_eq!(r.value("b", VarType::Boolean).unwrap(), Value::Boolean(true));
    }
}
