//! Typed reads and writes of a model's fields through the table's accessors, and the value
//! checks of `fmi2Set*`.

use crate::description::ScalarVariable;
use crate::variable::{Access, CodedAccess, Value, VarType};

/// A Rust type that stores one FMI base type.
pub trait Slot<M>: Sized + Clone {
    /// The FMI type it stores.
    const TYPE: VarType;
    /// Element `index` of the storage behind `access`, if it holds this type.
    fn get(access: &Access<M>, model: &mut M, index: usize) -> Option<Self>;
    /// Stores `value` as element `index`; `false` if the storage is not of this type or
    /// cannot hold the value (a code its type does not have).
    fn put(access: &Access<M>, model: &mut M, index: usize, value: Self) -> bool;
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
/// with `$check` as the value check of `fmi2Set*` and `$coded` how coded storage (`Access::Coded`)
/// reads and writes it, if it can.
macro_rules! slot {
    ($rust:ty, $variant:ident, $check:expr, $coded_get:expr, $coded_put:expr) => {
        impl<M> Slot<M> for $rust {
            const TYPE: VarType = VarType::$variant;
            fn get(access: &Access<M>, model: &mut M, index: usize) -> Option<Self> {
                match access {
                    Access::$variant(f) => f(model).get(index).cloned(),
                    Access::Coded(c) => {
                        let get: fn(&CodedAccess<M>, &mut M) -> Option<Self> = $coded_get;
                        get(c, model)
                    }
                    _ => None,
                }
            }
            fn put(access: &Access<M>, model: &mut M, index: usize, value: Self) -> bool {
                match access {
                    Access::$variant(f) => f(model).get_mut(index).map(|x| *x = value).is_some(),
                    Access::Coded(c) => {
                        let put: fn(&CodedAccess<M>, &mut M, Self) -> bool = $coded_put;
                        put(c, model, value)
                    }
                    _ => false,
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

slot!(f64, Real, finite_in_bounds, |_, _| None, |_, _, _| false);
slot!(i32, Integer, |i, var| bounds(f64::from(*i), var), |c, m| Some((c.get)(m)), |c, m, v| (c.set)(m, v));
slot!(bool, Boolean, |_, _| Ok(()), |_, _| None, |_, _, _| false);
slot!(String, String, |_, _| Ok(()), |_, _| None, |_, _, _| false);

/// Reads the value of the variable `access` points at.
pub fn read<M, T: Slot<M>>(access: &(Access<M>, usize), model: &mut M) -> T {
    T::get(&access.0, model, access.1).expect("the caller checked the variable's type")
}

/// Writes the value of the variable `access` points at; `false` (nothing written) for a code
/// that coded storage cannot hold.
pub fn write<M, T: Slot<M>>(access: &(Access<M>, usize), model: &mut M, value: T) -> bool {
    T::put(&access.0, model, access.1, value)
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
        T::from_value(v).is_some_and(|x| write(a, m, x))
    }
    match access.0.var_type() {
        VarType::Real => put::<M, f64>(access, model, value),
        VarType::Integer => put::<M, i32>(access, model, value),
        VarType::Boolean => put::<M, bool>(access, model, value),
        VarType::String => put::<M, String>(access, model, value),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::variable::Declarations;

    /// A type with the codes 1 and 3 only.
    #[derive(Clone, Copy, Debug, PartialEq)]
    enum Odd {
        One,
        Three,
    }
    impl From<Odd> for i32 {
        fn from(v: Odd) -> i32 {
            match v {
                Odd::One => 1,
                Odd::Three => 3,
            }
        }
    }
    impl TryFrom<i32> for Odd {
        type Error = ();
        fn try_from(c: i32) -> Result<Odd, ()> {
            match c {
                1 => Ok(Odd::One),
                3 => Ok(Odd::Three),
                _ => Err(()),
            }
        }
    }

    struct M {
        odd: Odd,
        xs: Vec<f64>,
    }

    #[test]
    fn coded_storage_reads_codes_and_takes_only_codes() {
        let mut t = Declarations::<M>::default();
        t.coded("odd", |m: &mut M| &mut m.odd);
        t.real_slice("xs", 2, |m: &mut M| &mut m.xs[..]);
        let coded = (t.items[0].access.clone(), 0);
        let mut m = M { odd: Odd::One, xs: vec![1.0, 2.0] };
        assert_eq!(coded.0.var_type(), VarType::Integer);
        assert_eq!(read::<M, i32>(&coded, &mut m), 1);
        assert!(write::<M, i32>(&coded, &mut m, 3));
        assert_eq!(m.odd, Odd::Three);
        // Not a code: refused, the value stays.
        assert!(!write::<M, i32>(&coded, &mut m, 2));
        assert_eq!(m.odd, Odd::Three);
        assert!(!write_value(&coded, &mut m, &Value::Integer(7)));
        assert!(!write_value(&coded, &mut m, &Value::Real(1.0)), "not of the variable's type");
        assert_eq!(read_value(&coded, &mut m), Value::Integer(3));
        // A slice declared in a loop: element 2 is xs[1].
        let second = (t.items[1].access.clone(), 1);
        assert!(write::<M, f64>(&second, &mut m, 5.0));
        assert_eq!(m.xs, [1.0, 5.0]);
        assert_eq!(t.items[1].len, Some(2));
    }
}
