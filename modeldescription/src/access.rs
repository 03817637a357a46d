//! Typed reads and writes of a model's fields through the table's accessors, and the value
//! checks of `fmi2Set*`.

use crate::description::ScalarVariable;
use crate::variable::{Access, Value, VarType};

/// A Rust type that stores one FMI base type.
pub trait Slot<M>: Sized + Clone {
    /// The FMI type it stores.
    const TYPE: VarType;
    /// The storage slice behind `access`, if it holds this type.
    fn slice<'a>(access: &Access<M>, model: &'a mut M) -> Option<&'a mut [Self]>;
    /// Why `fmi2Set*` must refuse this value for `var` (not finite, out of bounds).
    fn check(&self, var: &ScalarVariable) -> Result<(), String>;
    /// As a [`Value`] (for FMU states and messages).
    fn to_value(&self) -> Value;
    /// From a [`Value`] of the right type.
    fn from_value(v: &Value) -> Option<Self>;
}

fn bounds(x: f64, var: &ScalarVariable) -> Result<(), String> {
    if let Some(lo) = var.min.filter(|lo| x < *lo) {
        return Err(format!("is below min = {lo}"));
    }
    if let Some(hi) = var.max.filter(|hi| x > *hi) {
        return Err(format!("is above max = {hi}"));
    }
    Ok(())
}

/// Implements [`Slot`] for a Rust type stored as `Access::$variant` / `Value::$variant`,
/// with `$check` as the value check of `fmi2Set*`.
macro_rules! slot {
    ($rust:ty, $variant:ident, $check:expr) => {
        impl<M> Slot<M> for $rust {
            const TYPE: VarType = VarType::$variant;
            fn slice<'a>(access: &Access<M>, model: &'a mut M) -> Option<&'a mut [Self]> {
                match access {
                    Access::$variant(f) => Some(f(model)),
                    _ => None,
                }
            }
            fn check(&self, var: &ScalarVariable) -> Result<(), String> {
                let check: fn(&Self, &ScalarVariable) -> Result<(), String> = $check;
                check(self, var)
            }
            fn to_value(&self) -> Value {
                Value::$variant(self.clone())
            }
            fn from_value(v: &Value) -> Option<Self> {
                match v {
                    Value::$variant(x) => Some(x.clone()),
                    _ => None,
                }
            }
        }
    };
}

fn finite_in_bounds(x: &f64, var: &ScalarVariable) -> Result<(), String> {
    if !x.is_finite() {
        return Err("is not finite".into());
    }
    bounds(*x, var)
}

slot!(f64, Real, finite_in_bounds);
slot!(i32, Integer, |i, var| bounds(f64::from(*i), var));
slot!(bool, Boolean, |_, _| Ok(()));
slot!(String, String, |_, _| Ok(()));

/// Reads the value of the variable `access` points at.
pub fn read<M, T: Slot<M>>(access: &(Access<M>, usize), model: &mut M) -> T {
    let s = T::slice(&access.0, model).expect("the caller checked the variable's type");
    s[access.1].clone()
}

/// Writes the value of the variable `access` points at.
pub fn write<M, T: Slot<M>>(access: &(Access<M>, usize), model: &mut M, value: T) {
    let s = T::slice(&access.0, model).expect("the caller checked the variable's type");
    s[access.1] = value;
}

/// Reads any variable as a [`Value`].
pub fn read_value<M>(access: &(Access<M>, usize), model: &mut M) -> Value {
    match access.0.var_type() {
        VarType::Real => <f64 as Slot<M>>::to_value(&read(access, model)),
        VarType::Integer => <i32 as Slot<M>>::to_value(&read(access, model)),
        VarType::Boolean => <bool as Slot<M>>::to_value(&read(access, model)),
        VarType::String => <String as Slot<M>>::to_value(&read(access, model)),
    }
}

/// Writes a [`Value`] of the variable's type; `false` if the type differs.
pub fn write_value<M>(access: &(Access<M>, usize), model: &mut M, value: &Value) -> bool {
    fn put<M, T: Slot<M>>(a: &(Access<M>, usize), m: &mut M, v: &Value) -> bool {
        T::from_value(v).map(|x| write(a, m, x)).is_some()
    }
    match access.0.var_type() {
        VarType::Real => put::<M, f64>(access, model, value),
        VarType::Integer => put::<M, i32>(access, model, value),
        VarType::Boolean => put::<M, bool>(access, model, value),
        VarType::String => put::<M, String>(access, model, value),
    }
}
