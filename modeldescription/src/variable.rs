//! The declaration side of the variable table: what a model writes to describe its variables.
//!
//! A model declares each variable (or array `name[1..n]`) once, with an accessor that maps it
//! to a field of the model's own struct. Everything else — value references, start values,
//! `modelDescription.xml`, the checks in every `fmi2Set*` — comes from this table.

use std::sync::Arc;

/// `causality` of a variable (FMI 2.0, section 2.2.7).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    /// Set by the importer before (fixed) or between steps (tunable).
    Parameter,
    /// Computed from parameters during initialization.
    CalculatedParameter,
    /// Set by the importer, typically connected to another FMU's output.
    Input,
    /// Computed by the model, read by the importer.
    Output,
    /// Internal, exposed for inspection.
    Local,
    /// The independent variable (time).
    Independent,
}

/// `variability` of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variability {
    /// Never changes.
    Constant,
    /// Fixed after initialization.
    Fixed,
    /// Constant between events: may be changed between steps.
    Tunable,
    /// Changes only at events / communication points.
    Discrete,
    /// Changes continuously (Real only).
    Continuous,
}

/// `initial` of a variable: how its start value is meant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Initial {
    /// The start value is the value.
    Exact,
    /// The start value is a guess the model may change during initialization.
    Approx,
    /// The model computes it during initialization; no start value.
    Calculated,
}

/// The four FMI 2.0 base types this layer supports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VarType {
    /// `fmi2Real` (f64).
    Real,
    /// `fmi2Integer` (i32).
    Integer,
    /// `fmi2Boolean` (bool).
    Boolean,
    /// `fmi2String` (String).
    String,
}

/// A typed value: a start value or a value saved in an FMU state.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// A Real value.
    Real(f64),
    /// An Integer value.
    Integer(i32),
    /// A Boolean value.
    Boolean(bool),
    /// A String value.
    String(String),
}

impl Value {
    /// The type of this value.
    pub fn var_type(&self) -> VarType {
        match self {
            Value::Real(_) => VarType::Real,
            Value::Integer(_) => VarType::Integer,
            Value::Boolean(_) => VarType::Boolean,
            Value::String(_) => VarType::String,
        }
    }
}

impl From<f64> for Value {
    fn from(v: f64) -> Self {
        Value::Real(v)
    }
}
impl From<i32> for Value {
    fn from(v: i32) -> Self {
        Value::Integer(v)
    }
}
impl From<bool> for Value {
    fn from(v: bool) -> Self {
        Value::Boolean(v)
    }
}
impl From<&str> for Value {
    fn from(v: &str) -> Self {
        Value::String(v.to_owned())
    }
}

/// One item of an [`EnumType`]: `<Item name value description/>`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EnumItem {
    /// Its integer value (what `fmi2GetInteger` / `fmi2SetInteger` exchange).
    pub value: i32,
    /// Its name, as tools show it.
    pub name: &'static str,
    /// What it means.
    pub description: &'static str,
}

/// An enumeration type (FMI 2.0 §2.2.3: a `SimpleType` with an `Enumeration`): the variables
/// declared with it are `<Enumeration declaredType="name"/>`, exchanged as Integers.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EnumType {
    /// The type's name, unique in the model description.
    pub name: &'static str,
    /// Its items, in value order.
    pub items: Vec<EnumItem>,
}

impl EnumType {
    /// A type of `(value, name, description)` items.
    pub fn new(name: &'static str, items: impl IntoIterator<Item = (i32, &'static str, &'static str)>) -> Self {
        let items = items.into_iter().map(|(value, name, description)| EnumItem { value, name, description }).collect();
        EnumType { name, items }
    }

    /// The item of `value`, if there is one.
    pub fn item(&self, value: i32) -> Option<&EnumItem> {
        self.items.iter().find(|i| i.value == value)
    }
}

/// Maps a model to the slice holding a variable (a scalar is a slice of one).
pub type Accessor<M, T> = Arc<dyn for<'a> Fn(&'a mut M) -> &'a mut [T] + Send + Sync>;

/// Where a variable's values live in the model, by type.
pub enum Access<M> {
    /// Real storage.
    Real(Accessor<M, f64>),
    /// Integer storage.
    Integer(Accessor<M, i32>),
    /// Boolean storage.
    Boolean(Accessor<M, bool>),
    /// String storage.
    String(Accessor<M, String>),
    /// Integer codes of a typed value (an enum, a set of bits) the model stores as its own
    /// type: read as its code, written only with a code of the type.
    Coded(CodedAccess<M>),
}

/// Stores the value of a code; `false` (nothing changed) if the type has no such code.
pub type CodeSetter<M> = Arc<dyn Fn(&mut M, i32) -> bool + Send + Sync>;

/// How the layer reads and writes a value stored as its own type ([`Access::Coded`]).
pub struct CodedAccess<M> {
    /// The value's code.
    pub get: Arc<dyn Fn(&mut M) -> i32 + Send + Sync>,
    /// Stores the value of a code.
    pub set: CodeSetter<M>,
}

impl<M> Clone for CodedAccess<M> {
    fn clone(&self) -> Self {
        CodedAccess { get: self.get.clone(), set: self.set.clone() }
    }
}

impl<M> Clone for Access<M> {
    fn clone(&self) -> Self {
        match self {
            Access::Real(a) => Access::Real(a.clone()),
            Access::Integer(a) => Access::Integer(a.clone()),
            Access::Boolean(a) => Access::Boolean(a.clone()),
            Access::String(a) => Access::String(a.clone()),
            Access::Coded(a) => Access::Coded(a.clone()),
        }
    }
}

impl<M> Access<M> {
    /// The type of the storage.
    pub fn var_type(&self) -> VarType {
        match self {
            Access::Real(_) => VarType::Real,
            Access::Integer(_) | Access::Coded(_) => VarType::Integer,
            Access::Boolean(_) => VarType::Boolean,
            Access::String(_) => VarType::String,
        }
    }
}

/// Gives a closure the higher-ranked signature an [`Accessor`] needs.
fn slice_accessor<M, T, F>(f: F) -> Accessor<M, T>
where
    F: for<'a> Fn(&'a mut M) -> &'a mut [T] + Send + Sync + 'static,
{
    Arc::new(f)
}

/// One declared variable or array, as the model wrote it; resolved and checked by
/// [`crate::Description`].
pub struct Declaration<M> {
    pub(crate) name: String,
    /// `None` for a scalar, `Some(n)` for `name[1..n]`.
    pub(crate) len: Option<usize>,
    pub(crate) access: Access<M>,
    pub(crate) causality: Option<Causality>,
    pub(crate) variability: Option<Variability>,
    pub(crate) initial: Option<Initial>,
    /// One value (for every element) or one per element.
    pub(crate) start: Vec<Value>,
    pub(crate) unit: Option<&'static str>,
    pub(crate) display_unit: Option<&'static str>,
    /// Per-element units of an array (`(unit, display unit or "")`), overriding `unit`.
    pub(crate) unit_each: Vec<(&'static str, &'static str)>,
    pub(crate) min: Option<f64>,
    pub(crate) max: Option<f64>,
    pub(crate) description: String,
    pub(crate) depends_on: Option<Vec<String>>,
    pub(crate) enumeration: Option<EnumType>,
    pub(crate) clock: bool,
}

impl<M> Declaration<M> {
    fn new(name: &str, len: Option<usize>, access: Access<M>) -> Self {
        Declaration {
            name: name.to_owned(),
            len,
            access,
            causality: None,
            variability: None,
            initial: None,
            start: Vec::new(),
            unit: None,
            display_unit: None,
            unit_each: Vec::new(),
            min: None,
            max: None,
            description: String::new(),
            depends_on: None,
            enumeration: None,
            clock: false,
        }
    }

    /// `causality="parameter"` (variability defaults to fixed).
    pub fn parameter(&mut self) -> &mut Self {
        self.causality = Some(Causality::Parameter);
        self
    }
    /// `causality="calculatedParameter"` (variability defaults to fixed).
    pub fn calculated_parameter(&mut self) -> &mut Self {
        self.causality = Some(Causality::CalculatedParameter);
        self
    }
    /// `causality="input"` (variability defaults to continuous for Real, discrete otherwise).
    pub fn input(&mut self) -> &mut Self {
        self.causality = Some(Causality::Input);
        self
    }
    /// `causality="output"`; declare its [`depends_on`](Self::depends_on) too.
    pub fn output(&mut self) -> &mut Self {
        self.causality = Some(Causality::Output);
        self
    }
    /// `causality="local"` (the default).
    pub fn local(&mut self) -> &mut Self {
        self.causality = Some(Causality::Local);
        self
    }
    /// `causality="independent"`: the time variable.
    pub fn independent(&mut self) -> &mut Self {
        self.causality = Some(Causality::Independent);
        self
    }
    /// A local, continuous Real the layer keeps at the FMU's time, readable like any local.
    ///
    /// The FMI 2.0 `independent` variable is optional, and importers built on the FMI Library
    /// 2.1 to 2.4 log an error for one without a start value (which the standard forbids): a clock gives
    /// the model and the importer the time without an independent variable.
    pub fn clock(&mut self) -> &mut Self {
        self.causality = Some(Causality::Local);
        self.variability = Some(Variability::Continuous);
        self.initial = Some(Initial::Calculated);
        self.clock = true;
        self
    }
    /// `variability="constant"`.
    pub fn constant(&mut self) -> &mut Self {
        self.variability = Some(Variability::Constant);
        self
    }
    /// `variability="fixed"`.
    pub fn fixed(&mut self) -> &mut Self {
        self.variability = Some(Variability::Fixed);
        self
    }
    /// `variability="tunable"`: a parameter the importer may change between steps.
    pub fn tunable(&mut self) -> &mut Self {
        self.variability = Some(Variability::Tunable);
        self
    }
    /// `variability="discrete"`.
    pub fn discrete(&mut self) -> &mut Self {
        self.variability = Some(Variability::Discrete);
        self
    }
    /// `variability="continuous"`.
    pub fn continuous(&mut self) -> &mut Self {
        self.variability = Some(Variability::Continuous);
        self
    }
    /// Sets `initial` explicitly (otherwise the standard's default for the combination).
    pub fn initial(&mut self, initial: Initial) -> &mut Self {
        self.initial = Some(initial);
        self
    }
    /// One start value for the variable, or for every element of an array.
    pub fn start(&mut self, v: impl Into<Value>) -> &mut Self {
        self.start = vec![v.into()];
        self
    }
    /// One start value per element of an array, in order `[1]`, `[2]`, ...
    pub fn start_each<V: Into<Value> + Clone>(&mut self, values: &[V]) -> &mut Self {
        self.start = values.iter().cloned().map(Into::into).collect();
        self
    }
    /// The SI unit (Real only); must be one of the table `UNITS` in `modeldescription/src/units.rs`.
    pub fn unit(&mut self, unit: &'static str) -> &mut Self {
        self.unit = Some(unit);
        self
    }
    /// One `(unit, display unit)` per element of an array (`""`: no display unit), for
    /// arrays whose elements differ, such as the joints of an arm with one prismatic joint.
    pub fn unit_each(&mut self, units: &[(&'static str, &'static str)]) -> &mut Self {
        self.unit_each = units.to_vec();
        self
    }
    /// The unit a person sees (e.g. `mm` for `m`, `deg` for `rad`).
    pub fn display_unit(&mut self, unit: &'static str) -> &mut Self {
        self.display_unit = Some(unit);
        self
    }
    /// Lower bound (Real, Integer); `fmi2Set*` refuses values below it.
    pub fn min(&mut self, min: f64) -> &mut Self {
        self.min = Some(min);
        self
    }
    /// Upper bound (Real, Integer); `fmi2Set*` refuses values above it.
    pub fn max(&mut self, max: f64) -> &mut Self {
        self.max = Some(max);
        self
    }
    /// The `description` attribute.
    pub fn describe(&mut self, text: &str) -> &mut Self {
        self.description = text.to_owned();
        self
    }
    /// An Integer whose values are the items of `ty`: declared as `<Enumeration
    /// declaredType=...>` with `ty` among the `TypeDefinitions` (still `fmi2Get/SetInteger`).
    /// Its start value and bounds must be items of the type.
    pub fn enumeration(&mut self, ty: EnumType) -> &mut Self {
        self.enumeration = Some(ty);
        self
    }
    /// For an output: the inputs (by name; an array name means all its elements) its value
    /// depends on directly within a step. `&[]` says it depends on no input.
    pub fn depends_on(&mut self, inputs: &[&str]) -> &mut Self {
        self.depends_on = Some(inputs.iter().map(|s| (*s).to_owned()).collect());
        self
    }
}

/// The table a model fills in [`crate::Model::declare`]: variables in value-reference order.
pub struct Declarations<M> {
    pub(crate) items: Vec<Declaration<M>>,
}

impl<M: 'static> Default for Declarations<M> {
    fn default() -> Self {
        Declarations { items: Vec::new() }
    }
}

impl<M: 'static> Declarations<M> {
    fn push(&mut self, d: Declaration<M>) -> &mut Declaration<M> {
        self.items.push(d);
        self.items.last_mut().expect("just pushed")
    }

    /// A scalar Real variable stored in the field `f` returns.
    pub fn real(&mut self, name: &str, f: fn(&mut M) -> &mut f64) -> &mut Declaration<M> {
        let a = slice_accessor(move |m: &mut M| std::slice::from_mut(f(m)));
        self.push(Declaration::new(name, None, Access::Real(a)))
    }
    /// A Real array `name[1..N]` stored in the array field `f` returns.
    pub fn real_array<const N: usize>(&mut self, name: &str, f: fn(&mut M) -> &mut [f64; N]) -> &mut Declaration<M> {
        let a = slice_accessor(move |m: &mut M| &mut f(m)[..]);
        self.push(Declaration::new(name, Some(N), Access::Real(a)))
    }
    /// A Real array `name[1..len]` (a scalar for `len` 1) in the slice `f` returns, which must
    /// be `len` long: for tables the model builds in a loop, where the length is known only
    /// at run time.
    pub fn real_slice<F>(&mut self, name: &str, len: usize, f: F) -> &mut Declaration<M>
    where
        F: for<'a> Fn(&'a mut M) -> &'a mut [f64] + Send + Sync + 'static,
    {
        let len = if len == 1 { None } else { Some(len) };
        self.push(Declaration::new(name, len, Access::Real(slice_accessor(f))))
    }
    /// A scalar Integer variable holding the code of a typed value (an enum with its code
    /// table, a set of bits) stored as its own type: `fmi2SetInteger` and restored states can
    /// store only codes of the type.
    pub fn coded<T, F>(&mut self, name: &str, f: F) -> &mut Declaration<M>
    where
        T: Copy + Into<i32> + TryFrom<i32> + 'static,
        F: for<'a> Fn(&'a mut M) -> &'a mut T + Send + Sync + 'static,
    {
        let f = Arc::new(f);
        let g = f.clone();
        let access = CodedAccess {
            get: Arc::new(move |m: &mut M| (*f(m)).into()),
            set: Arc::new(move |m: &mut M, code: i32| T::try_from(code).map(|v| *g(m) = v).is_ok()),
        };
        self.push(Declaration::new(name, None, Access::Coded(access)))
    }
    /// A scalar Integer variable.
    pub fn integer(&mut self, name: &str, f: fn(&mut M) -> &mut i32) -> &mut Declaration<M> {
        let a = slice_accessor(move |m: &mut M| std::slice::from_mut(f(m)));
        self.push(Declaration::new(name, None, Access::Integer(a)))
    }
    /// A scalar Integer variable in the field a closure returns (for tables the model builds
    /// in a loop).
    pub fn integer_with<F>(&mut self, name: &str, f: F) -> &mut Declaration<M>
    where
        F: for<'a> Fn(&'a mut M) -> &'a mut i32 + Send + Sync + 'static,
    {
        let a = slice_accessor(move |m: &mut M| std::slice::from_mut(f(m)));
        self.push(Declaration::new(name, None, Access::Integer(a)))
    }
    /// An Integer array `name[1..N]`.
    pub fn integer_array<const N: usize>(&mut self, name: &str, f: fn(&mut M) -> &mut [i32; N]) -> &mut Declaration<M> {
        let a = slice_accessor(move |m: &mut M| &mut f(m)[..]);
        self.push(Declaration::new(name, Some(N), Access::Integer(a)))
    }
    /// A scalar Boolean variable.
    pub fn boolean(&mut self, name: &str, f: fn(&mut M) -> &mut bool) -> &mut Declaration<M> {
        let a = slice_accessor(move |m: &mut M| std::slice::from_mut(f(m)));
        self.push(Declaration::new(name, None, Access::Boolean(a)))
    }
    /// A scalar Boolean variable in the field a closure returns (for tables the model builds
    /// in a loop).
    pub fn boolean_with<F>(&mut self, name: &str, f: F) -> &mut Declaration<M>
    where
        F: for<'a> Fn(&'a mut M) -> &'a mut bool + Send + Sync + 'static,
    {
        let a = slice_accessor(move |m: &mut M| std::slice::from_mut(f(m)));
        self.push(Declaration::new(name, None, Access::Boolean(a)))
    }
    /// A Boolean array `name[1..N]`.
    pub fn boolean_array<const N: usize>(
        &mut self,
        name: &str,
        f: fn(&mut M) -> &mut [bool; N],
    ) -> &mut Declaration<M> {
        let a = slice_accessor(move |m: &mut M| &mut f(m)[..]);
        self.push(Declaration::new(name, Some(N), Access::Boolean(a)))
    }
    /// A scalar String variable.
    pub fn string(&mut self, name: &str, f: fn(&mut M) -> &mut String) -> &mut Declaration<M> {
        let a = slice_accessor(move |m: &mut M| std::slice::from_mut(f(m)));
        self.push(Declaration::new(name, None, Access::String(a)))
    }
}
