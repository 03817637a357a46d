//! Drives the dahlquist example through its generated `fmi2*` functions, as an importer would,
//! recording every log line the layer sends.

#![allow(dead_code)]

use std::ffi::{c_char, CStr, CString};
use std::ptr;

use modeldescription::ffi::*;
pub use modeldescription::importer::{callbacks, Entry, Log};
use modeldescription::{Description, Model};

use crate::dahlquist::{__fmi2_exports as fmi, Dahlquist};

fn owned(p: *const c_char) -> String {
    if p.is_null() {
        return "<NULL>".into();
    }
    unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
}

pub fn guid() -> String {
    Description::<Dahlquist>::of_model().unwrap().guid().to_owned()
}

pub fn vr(name: &str) -> u32 {
    Description::<Dahlquist>::of_model().unwrap().value_reference(name).unwrap_or_else(|| panic!("no {name}"))
}

/// An instance plus its log. Freed on drop.
pub struct Fmu {
    pub c: fmi2Component,
    pub log: Box<Log>,
}

// The point of the thread tests: an instance may be used from another thread.
unsafe impl Send for Fmu {}

pub fn instantiate(name: &str, kind: fmi2Type, guid: &str, resources: Option<&str>, logging_on: bool) -> Fmu {
    let log = Box::new(Log::default());
    let cb = callbacks(&log);
    let name = CString::new(name).unwrap();
    let guid = CString::new(guid).unwrap();
    let res = resources.map(|r| CString::new(r).unwrap());
    let c = unsafe {
        fmi::fmi2Instantiate(
            name.as_ptr(),
            kind,
            guid.as_ptr(),
            res.as_ref().map_or(ptr::null(), |r| r.as_ptr()),
            &cb,
            0,
            logging_on as fmi2Boolean,
        )
    };
    Fmu { c, log }
}

impl Fmu {
    pub fn new(name: &str) -> Fmu {
        let f = instantiate(name, FMI2_CO_SIMULATION, &guid(), None, false);
        assert!(!f.c.is_null(), "{:?}", f.messages());
        f
    }

    /// Instantiated, set up (start 0, no stop), initialized.
    pub fn ready(name: &str) -> Fmu {
        let f = Fmu::new(name);
        assert_eq!(f.setup(None, 0.0, None), FMI2_OK);
        assert_eq!(f.enter(), FMI2_OK);
        assert_eq!(f.exit(), FMI2_OK);
        f
    }

    pub fn messages(&self) -> Vec<String> {
        self.log.0.lock().unwrap().iter().map(|e| e.message.clone()).collect()
    }
    pub fn entries(&self) -> Vec<Entry> {
        self.log.0.lock().unwrap().clone()
    }
    pub fn last(&self) -> String {
        self.messages().last().cloned().unwrap_or_default()
    }
    pub fn clear(&self) {
        self.log.0.lock().unwrap().clear();
    }

    pub fn setup(&self, tol: Option<f64>, start: f64, stop: Option<f64>) -> fmi2Status {
        unsafe {
            fmi::fmi2SetupExperiment(
                self.c,
                tol.is_some() as i32,
                tol.unwrap_or(0.0),
                start,
                stop.is_some() as i32,
                stop.unwrap_or(0.0),
            )
        }
    }
    pub fn enter(&self) -> fmi2Status {
        unsafe { fmi::fmi2EnterInitializationMode(self.c) }
    }
    pub fn exit(&self) -> fmi2Status {
        unsafe { fmi::fmi2ExitInitializationMode(self.c) }
    }
    pub fn step(&self, t: f64, h: f64) -> fmi2Status {
        unsafe { fmi::fmi2DoStep(self.c, t, h, 1) }
    }
    pub fn terminate(&self) -> fmi2Status {
        unsafe { fmi::fmi2Terminate(self.c) }
    }
    pub fn reset(&self) -> fmi2Status {
        unsafe { fmi::fmi2Reset(self.c) }
    }
    pub fn debug_logging(&self, on: bool, cats: &[&str]) -> fmi2Status {
        let owned: Vec<CString> = cats.iter().map(|c| CString::new(*c).unwrap()).collect();
        let ptrs: Vec<*const c_char> = owned.iter().map(|c| c.as_ptr()).collect();
        unsafe { fmi::fmi2SetDebugLogging(self.c, on as i32, ptrs.len(), ptrs.as_ptr()) }
    }

    pub fn get_real(&self, vrs: &[u32]) -> (fmi2Status, Vec<f64>) {
        let mut v = vec![f64::NAN; vrs.len()];
        let s = unsafe { fmi::fmi2GetReal(self.c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr()) };
        (s, v)
    }
    pub fn real(&self, name: &str) -> f64 {
        let (s, v) = self.get_real(&[vr(name)]);
        assert_eq!(s, FMI2_OK, "{:?}", self.messages());
        v[0]
    }
    pub fn set_real(&self, vrs: &[u32], values: &[f64]) -> fmi2Status {
        unsafe { fmi::fmi2SetReal(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
    }
    pub fn get_integer(&self, vrs: &[u32]) -> (fmi2Status, Vec<i32>) {
        let mut v = vec![i32::MIN; vrs.len()];
        let s = unsafe { fmi::fmi2GetInteger(self.c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr()) };
        (s, v)
    }
    pub fn set_integer(&self, vrs: &[u32], values: &[i32]) -> fmi2Status {
        unsafe { fmi::fmi2SetInteger(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
    }
    pub fn get_boolean(&self, vrs: &[u32]) -> (fmi2Status, Vec<i32>) {
        let mut v = vec![-1; vrs.len()];
        let s = unsafe { fmi::fmi2GetBoolean(self.c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr()) };
        (s, v)
    }
    pub fn set_boolean(&self, vrs: &[u32], values: &[i32]) -> fmi2Status {
        unsafe { fmi::fmi2SetBoolean(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
    }
    pub fn get_string(&self, vrs: &[u32]) -> (fmi2Status, Vec<String>) {
        let mut v = vec![ptr::null(); vrs.len()];
        let s = unsafe { fmi::fmi2GetString(self.c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr()) };
        (s, v.into_iter().map(owned).collect())
    }
    pub fn set_string(&self, vrs: &[u32], values: &[&str]) -> fmi2Status {
        let owned: Vec<CString> = values.iter().map(|c| CString::new(*c).unwrap()).collect();
        let ptrs: Vec<*const c_char> = owned.iter().map(|c| c.as_ptr()).collect();
        unsafe { fmi::fmi2SetString(self.c, vrs.as_ptr(), vrs.len(), ptrs.as_ptr()) }
    }

    pub fn get_state(&self) -> fmi2FMUstate {
        let mut s: fmi2FMUstate = ptr::null_mut();
        assert_eq!(unsafe { fmi::fmi2GetFMUstate(self.c, &mut s) }, FMI2_OK, "{:?}", self.messages());
        s
    }
    pub fn set_state(&self, s: fmi2FMUstate) -> fmi2Status {
        unsafe { fmi::fmi2SetFMUstate(self.c, s) }
    }
    pub fn free_state(&self, mut s: fmi2FMUstate) {
        assert_eq!(unsafe { fmi::fmi2FreeFMUstate(self.c, &mut s) }, FMI2_OK);
        assert!(s.is_null());
    }
    pub fn serialize(&self, s: fmi2FMUstate) -> Vec<u8> {
        let mut size = 0usize;
        assert_eq!(unsafe { fmi::fmi2SerializedFMUstateSize(self.c, s, &mut size) }, FMI2_OK);
        let mut buf = vec![0u8; size];
        let st = unsafe { fmi::fmi2SerializeFMUstate(self.c, s, buf.as_mut_ptr() as *mut fmi2Byte, size) };
        assert_eq!(st, FMI2_OK, "{:?}", self.messages());
        buf
    }
    pub fn deserialize(&self, bytes: &[u8]) -> (fmi2Status, fmi2FMUstate) {
        let mut s: fmi2FMUstate = ptr::null_mut();
        let st =
            unsafe { fmi::fmi2DeSerializeFMUstate(self.c, bytes.as_ptr() as *const fmi2Byte, bytes.len(), &mut s) };
        (st, s)
    }
    pub fn last_successful_time(&self) -> (fmi2Status, f64) {
        let mut t = f64::NAN;
        let s = unsafe { fmi::fmi2GetRealStatus(self.c, FMI2_LAST_SUCCESSFUL_TIME, &mut t) };
        (s, t)
    }
    pub fn terminated(&self) -> (fmi2Status, bool) {
        let mut b = -1;
        let s = unsafe { fmi::fmi2GetBooleanStatus(self.c, FMI2_TERMINATED, &mut b) };
        (s, b == 1)
    }

    /// Every output and the hidden-state-dependent mean, as bits, for identity checks.
    pub fn outputs(&self) -> Vec<u64> {
        let names = ["x", "der_x", "mean_x", "time"];
        let vrs: Vec<u32> = names.iter().map(|n| vr(n)).collect();
        let (s, v) = self.get_real(&vrs);
        assert_eq!(s, FMI2_OK);
        let (s, steps) = self.get_integer(&[vr("steps")]);
        assert_eq!(s, FMI2_OK);
        v.iter().map(|x| x.to_bits()).chain([steps[0] as u64]).collect()
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        unsafe { fmi::fmi2FreeInstance(self.c) };
    }
}

/// The model's own closed form with constant forcing `f`: x(t) = f/k + (x0 - f/k) e^{-kt}.
pub fn closed_form(x0: f64, k: f64, f: f64, t: f64) -> f64 {
    f / k + (x0 - f / k) * (-k * t).exp()
}

/// Keeps the trait in scope for `Dahlquist::INFO` in tests.
pub fn model_identifier() -> &'static str {
    Dahlquist::INFO.model_identifier
}
