//! The resolved, checked variable table of a model: value references, the XML, the GUID.

use std::fmt;

use crate::model::{Model, ModelInfo};
use crate::rules::{self, allowed_initials, causality_name, default_variability, type_name};
use crate::variable::{Access, Causality, Declaration, Declarations, EnumType, Initial, Value, VarType};
use crate::variable::{Value as V, Variability};
use crate::{guid, units, xml};

/// One scalar variable of `ModelVariables` (an array declaration gives one per element).
#[derive(Clone, Debug, PartialEq)]
pub struct ScalarVariable {
    /// Its name, e.g. `master.q[1]`.
    pub name: String,
    /// `valueReference`: unique across all types, in declaration order from 0.
    pub value_reference: u32,
    /// The base type.
    pub var_type: VarType,
    /// `causality`.
    pub causality: Causality,
    /// `variability`.
    pub variability: Variability,
    /// `initial`, `None` where the standard has no such attribute (inputs, independent).
    pub initial: Option<Initial>,
    /// `start`, present exactly where the standard requires it.
    pub start: Option<Value>,
    /// `unit` (Real).
    pub unit: Option<&'static str>,
    /// `displayUnit` (Real).
    pub display_unit: Option<&'static str>,
    /// `min`.
    pub min: Option<f64>,
    /// `max`.
    pub max: Option<f64>,
    /// `description`.
    pub description: String,
    /// For outputs: 1-based `ModelVariables` indices of the inputs it depends on directly.
    pub dependencies: Option<Vec<usize>>,
    /// The enumeration type of an Integer declared as `<Enumeration declaredType=...>`.
    pub declared_type: Option<EnumType>,
    /// The layer keeps it at the time (the independent variable, or a declared clock).
    pub keeps_time: bool,
}

/// Why a table was refused.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TableError(pub String);

impl fmt::Display for TableError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "invalid variable table: {}", self.0)
    }
}

impl std::error::Error for TableError {}

fn err<T>(msg: String) -> Result<T, TableError> {
    Err(TableError(msg))
}

/// The checked table of a model, its `modelDescription.xml` and GUID.
pub struct Description<M> {
    /// Names and default experiment.
    pub info: ModelInfo,
    /// Every scalar variable; the value reference is the position in this list.
    pub variables: Vec<ScalarVariable>,
    access: Vec<(Access<M>, usize)>,
    guid: String,
    xml: String,
    /// The same description with coded variables as plain Integers ([`crate::Codes::Integers`]).
    integer_codes: (String, String),
}

impl<M: Model> Description<M> {
    /// Builds and checks the table [`Model::declare`] writes.
    pub fn of_model() -> Result<Self, TableError> {
        let mut decls = Declarations::default();
        M::declare(&mut decls);
        Self::build(M::INFO, decls)
    }
}

impl<M: 'static> Description<M> {
    /// Expands arrays, applies the standard's defaults, checks every rule and renders the XML.
    pub fn build(info: ModelInfo, decls: Declarations<M>) -> Result<Self, TableError> {
        check_info(&info)?;
        let mut variables = Vec::new();
        let mut access = Vec::new();
        // (first index, count) of every declaration, to resolve dependencies by name.
        let mut spans = Vec::with_capacity(decls.items.len());
        for d in &decls.items {
            let first = variables.len();
            expand(d, &mut variables)?;
            for k in 0..variables.len() - first {
                access.push((d.access.clone(), k));
            }
            spans.push((first, variables.len() - first));
        }
        check_unique(&variables)?;
        enum_types(&variables)?;
        if variables.iter().filter(|v| v.keeps_time).count() > 1 {
            return err("more than one variable keeps the time (causality=independent or a clock)".into());
        }
        for (d, &(first, count)) in decls.items.iter().zip(&spans) {
            let deps = resolve_dependencies(d, &decls, &spans, &variables)?;
            for v in &mut variables[first..first + count] {
                v.dependencies = deps.clone();
            }
        }
        let render = |codes| {
            let guid = guid::guid_of(&xml::emit(&info, &variables, "", codes));
            let xml = xml::emit(&info, &variables, &guid, codes);
            (guid, xml)
        };
        let (guid, xml) = render(crate::Codes::Enumerations);
        let integer_codes = render(crate::Codes::Integers);
        Ok(Description { info, variables, access, guid, xml, integer_codes })
    }

    /// The GUID: a hash of the XML rendered without it.
    pub fn guid(&self) -> &str {
        &self.guid
    }

    /// The complete `modelDescription.xml`.
    pub fn xml(&self) -> &str {
        &self.xml
    }

    /// The GUID and `modelDescription.xml` rendered with `codes`: the binary is the same, and
    /// `fmi2Instantiate` accepts either GUID.
    pub fn rendered(&self, codes: crate::Codes) -> (&str, &str) {
        match codes {
            crate::Codes::Enumerations => (&self.guid, &self.xml),
            crate::Codes::Integers => (&self.integer_codes.0, &self.integer_codes.1),
        }
    }

    /// Whether `guid` is the GUID of one of this binary's renderings.
    pub fn accepts_guid(&self, guid: &str) -> bool {
        guid == self.guid || guid == self.integer_codes.0
    }

    /// The value reference of a scalar variable (`"master.q[2]"`).
    pub fn value_reference(&self, name: &str) -> Option<u32> {
        self.variables.iter().find(|v| v.name == name).map(|v| v.value_reference)
    }

    /// Whether `value` passes the check `fmi2Set*` makes for the variable `name` (type, finite,
    /// min/max): for a model's own copies of its variables (e.g. the parameters in force,
    /// saved in its FMU-state bytes), so a restored copy is checked like the variable itself.
    pub fn check_value(&self, name: &str, value: &Value) -> Result<(), String> {
        use crate::access::Slot;
        let var = self.variables.iter().find(|v| v.name == name).ok_or_else(|| format!("no variable `{name}`"))?;
        let checked = match (value, var.var_type) {
            (Value::Real(x), VarType::Real) => <f64 as Slot<M>>::check(x, var),
            (Value::Integer(i), VarType::Integer) => <i32 as Slot<M>>::check(i, var),
            (Value::Boolean(_), VarType::Boolean) | (Value::String(_), VarType::String) => Ok(()),
            _ => Err(format!("is not of type {:?}", var.var_type)),
        };
        checked.map_err(|why| format!("value {value:?} for `{name}` {why}"))
    }

    /// The variable a value reference names.
    pub fn variable(&self, vr: u32) -> Option<&ScalarVariable> {
        self.variables.get(vr as usize)
    }

    pub(crate) fn access(&self, vr: u32) -> &(Access<M>, usize) {
        &self.access[vr as usize]
    }

    /// 1-based indices of `ModelStructure/Outputs`: every output, in order.
    pub fn outputs(&self) -> Vec<usize> {
        xml::output_indices(&self.variables)
    }

    /// 1-based indices of `ModelStructure/InitialUnknowns`.
    pub fn initial_unknowns(&self) -> Vec<usize> {
        xml::initial_unknown_indices(&self.variables)
    }
}

fn is_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

fn check_info(info: &ModelInfo) -> Result<(), TableError> {
    if !is_identifier(info.model_identifier) {
        return err(format!(
            "modelIdentifier `{}` must be a C identifier (it names the shared library)",
            info.model_identifier
        ));
    }
    if info.model_name.is_empty() {
        return err("modelName is empty".into());
    }
    let e = &info.default_experiment;
    let bad = !e.start_time.is_finite()
        || e.stop_time.is_some_and(|s| !s.is_finite() || s <= e.start_time)
        || e.step_size.is_some_and(|h| !h.is_finite() || h <= 0.0)
        || e.tolerance.is_some_and(|t| !t.is_finite() || t <= 0.0);
    if bad {
        return err(format!("DefaultExperiment {e:?} is not finite, positive and ordered"));
    }
    Ok(())
}

/// One part of a structured name: a C identifier, or an element of an array of records,
/// `identifier[i]` with `i` a positive integer (FMI 2.0 §2.2.9: `env[2].shape`).
fn is_part(s: &str) -> bool {
    match s.strip_suffix(']').and_then(|s| s.split_once('[')) {
        Some((id, index)) => {
            is_identifier(id)
                && !index.starts_with('0')
                && !index.is_empty()
                && index.bytes().all(|b| b.is_ascii_digit())
        }
        None => is_identifier(s),
    }
}

/// A structured name as `name.sub.leaf`, each part before the leaf a C identifier or a record
/// array's element `part[i]`, the leaf an identifier (arrays of scalars add their `[i]`).
fn check_name(name: &str) -> Result<(), TableError> {
    let (records, leaf) = name.rsplit_once('.').unwrap_or(("", name));
    if is_identifier(leaf) && (records.is_empty() || records.split('.').all(is_part)) {
        Ok(())
    } else {
        err(format!(
            "name `{name}` is not a structured name (identifiers separated by '.'; declare \
             arrays with real_array etc., which add [i])"
        ))
    }
}

fn expand(d: &Declaration<impl Sized>, out: &mut Vec<ScalarVariable>) -> Result<(), TableError> {
    check_name(&d.name)?;
    let n = d.len.unwrap_or(1);
    if n == 0 {
        return err(format!("array `{}` has no elements", d.name));
    }
    let ty = d.access.var_type();
    let causality = d.causality.unwrap_or(Causality::Local);
    let variability = d.variability.unwrap_or_else(|| default_variability(causality, ty));
    let ctx = |msg: String| {
        TableError(format!(
            "`{}` (causality={}, variability={}): {msg}",
            d.name,
            causality_name(causality),
            rules::variability_name(variability)
        ))
    };
    let initial = match allowed_initials(causality, variability).map_err(|m| ctx(m.into()))? {
        None if d.initial.is_some() => {
            return Err(ctx("this combination has no initial attribute".into()));
        }
        None => None,
        Some(list) => match d.initial {
            None => Some(list[0]),
            Some(i) if list.contains(&i) => Some(i),
            Some(i) => {
                let names: Vec<_> = list.iter().map(|&i| rules::initial_name(i)).collect();
                return Err(ctx(format!(
                    "initial={} is not allowed here (allowed: {})",
                    rules::initial_name(i),
                    names.join(", ")
                )));
            }
        },
    };
    if variability == Variability::Continuous && ty != VarType::Real {
        return Err(ctx(format!("a {} cannot be continuous", type_name(ty))));
    }
    check_attributes(d, ty).map_err(|e| ctx(e.0))?;
    let required = rules::start_required(causality, initial);
    let starts = match (d.start.len(), required) {
        (0, true) => return Err(ctx("a start value is required".into())),
        (0, false) => vec![None; n],
        (_, false) => {
            let why = match causality {
                Causality::Independent => "the independent variable has none",
                _ => "initial=calculated forbids it",
            };
            return Err(ctx(format!("a start value is not allowed: {why}")));
        }
        (1, true) => vec![Some(d.start[0].clone()); n],
        (k, true) if k == n => d.start.iter().cloned().map(Some).collect(),
        (k, true) => return Err(ctx(format!("{k} start values for {n} elements"))),
    };
    for (i, start) in starts.into_iter().enumerate() {
        if let Some(s) = &start {
            check_start(s, ty, d.min, d.max).map_err(|e| ctx(e.0))?;
        }
        let name = match d.len {
            None => d.name.clone(),
            Some(_) => format!("{}[{}]", d.name, i + 1),
        };
        out.push(ScalarVariable {
            name,
            value_reference: out.len() as u32,
            var_type: ty,
            causality,
            variability,
            initial,
            start,
            unit: d.unit_each.get(i).map(|u| u.0).or(d.unit),
            display_unit: match d.unit_each.get(i) {
                Some((_, "")) => None,
                Some((_, du)) => Some(*du),
                None => d.display_unit,
            },
            min: d.min,
            max: d.max,
            description: d.description.clone(),
            dependencies: None,
            declared_type: d.enumeration.clone(),
            keeps_time: d.clock || causality == Causality::Independent,
        });
    }
    Ok(())
}

fn check_unit(ty: VarType, unit: Option<&str>, display_unit: Option<&str>) -> Result<(), TableError> {
    if ty != VarType::Real && (unit.is_some() || display_unit.is_some()) {
        return err(format!("a {} has no unit", type_name(ty)));
    }
    if let Some(u) = unit {
        let Some(def) = units::find(u) else {
            return err(format!("unit `{u}` is not in UNITS of modeldescription/src/units.rs"));
        };
        if let Some(du) = display_unit {
            if !def.display.iter().any(|x| x.name == du) {
                return err(format!("`{du}` is not a display unit of `{u}`"));
            }
        }
    } else if display_unit.is_some() {
        return err("a displayUnit needs a unit".into());
    }
    Ok(())
}

fn check_attributes(d: &Declaration<impl Sized>, ty: VarType) -> Result<(), TableError> {
    check_unit(ty, d.unit, d.display_unit)?;
    if !d.unit_each.is_empty() {
        if d.unit.is_some() || d.display_unit.is_some() {
            return err("give either unit/display_unit or unit_each, not both".into());
        }
        if d.len != Some(d.unit_each.len()) {
            return err(format!("{} units in unit_each for {:?} elements", d.unit_each.len(), d.len));
        }
        for (u, du) in &d.unit_each {
            check_unit(ty, Some(u), if du.is_empty() { None } else { Some(du) })?;
        }
    }
    if matches!(ty, VarType::Boolean | VarType::String) && (d.min.is_some() || d.max.is_some()) {
        return err(format!("a {} has no min/max", type_name(ty)));
    }
    for b in [d.min, d.max].into_iter().flatten() {
        let int_ok = b.fract() == 0.0 && b >= i32::MIN as f64 && b <= i32::MAX as f64;
        if !b.is_finite() || (ty == VarType::Integer && !int_ok) {
            return err(format!("bound {b} is not a finite {}", type_name(ty)));
        }
    }
    if let (Some(lo), Some(hi)) = (d.min, d.max) {
        if lo > hi {
            return err(format!("min {lo} > max {hi}"));
        }
    }
    if let Some(e) = &d.enumeration {
        check_enumeration(e, ty, d)?;
    }
    if d.depends_on.is_some() && d.causality != Some(Causality::Output) {
        return err("only outputs declare dependencies".into());
    }
    if d.depends_on.is_none() && d.causality == Some(Causality::Output) {
        return err("an output must declare depends_on(&[..]) (use &[] for none)".into());
    }
    Ok(())
}

fn check_enumeration(e: &EnumType, ty: VarType, d: &Declaration<impl Sized>) -> Result<(), TableError> {
    if ty != VarType::Integer {
        return err(format!("a {} cannot be of enumeration type {}", type_name(ty), e.name));
    }
    if !is_identifier(e.name) {
        return err(format!("enumeration type name `{}` is not an identifier", e.name));
    }
    if e.items.is_empty() {
        return err(format!("enumeration type {} has no items", e.name));
    }
    for (k, a) in e.items.iter().enumerate() {
        if a.name.is_empty() {
            return err(format!("enumeration type {}: item {} has no name", e.name, a.value));
        }
        if e.items[..k].iter().any(|b| b.value == a.value || b.name == a.name) {
            return err(format!("enumeration type {}: item {} `{}` is not unique", e.name, a.value, a.name));
        }
    }
    let starts = d.start.iter().filter_map(|v| match v {
        Value::Integer(i) => Some(f64::from(*i)),
        _ => None,
    });
    for x in [d.min, d.max].into_iter().flatten().chain(starts) {
        let is_item = x.fract() == 0.0 && x.abs() <= f64::from(i32::MAX) && e.item(x as i32).is_some();
        if !is_item {
            return err(format!("{x} (a start value or bound) is not an item of enumeration type {}", e.name));
        }
    }
    Ok(())
}

/// The enumeration types in use, each once by name, in order of first use; one name has
/// one list of items.
pub(crate) fn enum_types(vars: &[ScalarVariable]) -> Result<Vec<&EnumType>, TableError> {
    let mut types: Vec<&EnumType> = Vec::new();
    for t in vars.iter().filter_map(|v| v.declared_type.as_ref()) {
        match types.iter().find(|o| o.name == t.name) {
            Some(o) if *o != t => return err(format!("two enumeration types are called {}", t.name)),
            Some(_) => {}
            None => types.push(t),
        }
    }
    Ok(types)
}

fn check_start(s: &Value, ty: VarType, min: Option<f64>, max: Option<f64>) -> Result<(), TableError> {
    if s.var_type() != ty {
        return err(format!("start value {s:?} is not a {}", type_name(ty)));
    }
    let x = match *s {
        V::Real(x) if !x.is_finite() => return err(format!("start value {x} is not finite")),
        V::Real(x) => x,
        V::Integer(i) => i as f64,
        _ => return Ok(()),
    };
    if min.is_some_and(|lo| x < lo) || max.is_some_and(|hi| x > hi) {
        return err(format!("start value {x} is outside [min, max]"));
    }
    Ok(())
}

fn check_unique(vars: &[ScalarVariable]) -> Result<(), TableError> {
    let mut names: Vec<&str> = vars.iter().map(|v| v.name.as_str()).collect();
    names.sort_unstable();
    match names.windows(2).find(|w| w[0] == w[1]) {
        Some(w) => err(format!("two variables are named `{}`", w[0])),
        None => Ok(()),
    }
}

fn resolve_dependencies<M>(
    d: &Declaration<M>,
    decls: &Declarations<M>,
    spans: &[(usize, usize)],
    vars: &[ScalarVariable],
) -> Result<Option<Vec<usize>>, TableError> {
    let Some(names) = &d.depends_on else { return Ok(None) };
    let mut indices = Vec::new();
    for name in names {
        let found = decls.items.iter().position(|o| &o.name == name);
        let range = match found {
            Some(k) => spans[k].0..spans[k].0 + spans[k].1,
            None => match vars.iter().position(|v| &v.name == name) {
                Some(i) => i..i + 1,
                None => return err(format!("`{}` depends on unknown variable `{name}`", d.name)),
            },
        };
        for i in range {
            if !matches!(vars[i].causality, Causality::Input | Causality::Independent) {
                return err(format!(
                    "`{}` depends on `{}`, which is no input: outputs of a co-simulation FMU \
                     list only inputs (and the independent variable) as dependencies",
                    d.name, vars[i].name
                ));
            }
            indices.push(i + 1);
        }
    }
    indices.sort_unstable();
    indices.dedup();
    Ok(Some(indices))
}
