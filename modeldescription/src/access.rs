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
    fn check(&self, _var: &ScalarVariable) -> Result<(), String> {
        Ok(())
    }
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

impl<M> Slot<M> for f64 {
    const TYPE: VarType = VarType::Real;
    fn slice<'a>(access: &Access<M>, model: &'a mut M) -> Option<&'a mut [Self]> {
        match access {
            Access::Real(f) => Some(f(model)),
            _ => None,
        }
    }
    fn check(&self, var: &ScalarVariable) -> Result<(), String> {
        if !self.is_finite() {
            return Err("is not finite".into());
        }
        bounds(*self, var)
    }
    fn to_value(&self) -> Value {
        Value::Real(*self)
    }
    fn from_value(v: &Value) -> Option<Self> {
        match v {
            Value::Real(x) => Some(*x),
            _ => None,
        }
    }
}

impl<M> Slot<M> for i32 {
    const TYPE: VarType = VarType::Integer;
    fn slice<'a>(access: &Access<M>, model: &'a mut M) -> Option<&'a mut [Self]> {
        match access {
            Access::Integer(f) => Some(f(model)),
            _ => None,
        }
    }
    fn check(&self, var: &ScalarVariable) -> Result<(), String> {
        bounds(f64::from(*self), var)
    }
    fn to_value(&self) -> Value {
        Value::Integer(*self)
    }
    fn from_value(v: &Value) -> Option<Self> {
        match v {
            Value::Integer(x) => Some(*x),
            _ => None,
        }
    }
}

impl<M> Slot<M> for bool {
    const TYPE: VarType = VarType::Boolean;
    fn slice<'a>(access: &Access<M>, model: &'a mut M) -> Option<&'a mut [Self]> {
        match access {
            Access::Boolean(f) => Some(f(model)),
            _ => None,
        }
    }
    fn to_value(&self) -> Value {
        Value::Boolean(*self)
    }
    fn from_value(v: &Value) -> Option<Self> {
        match v {
            Value::Boolean(x) => Some(*x),
            _ => None,
        }
    }
}

impl<M> Slot<M> for String {
    const TYPE: VarType = VarType::String;
    fn slice<'a>(access: &Access<M>, model: &'a mut M) -> Option<&'a mut [Self]> {
        match access {
            Access::String(f) => Some(f(model)),
            _ => None,
        }
    }
    fn to_value(&self) -> Value {
        Value::String(self.clone())
    }
    fn from_value(v: &Value) -> Option<Self> {
        match v {
            Value::String(x) => Some(x.clone()),
            _ => None,
        }
    }
}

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
