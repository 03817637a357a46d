//! The FMI 2.0 rules on causality, variability and initial (section 2.2.7) and on start values.

use crate::variable::{Causality, Initial, VarType, Variability};

/// The legal `initial` values of a causality/variability pair, the first being the
/// standard's default; `Ok(None)` when the pair has no `initial` attribute (inputs, the
/// independent variable). `Err` explains why the pair itself is illegal.
pub fn allowed_initials(c: Causality, v: Variability) -> Result<Option<&'static [Initial]>, &'static str> {
    use Causality as C;
    use Initial::*;
    use Variability as V;
    const EXACT: &[Initial] = &[Exact];
    const CALC: &[Initial] = &[Calculated, Approx];
    const ANY: &[Initial] = &[Calculated, Exact, Approx];
    match (c, v) {
        (C::Independent, V::Continuous) => Ok(None),
        (C::Independent, _) => Err("the independent variable must be continuous (c)"),
        (C::Parameter | C::CalculatedParameter, V::Constant) => {
            Err("a constant is not a parameter: use causality local or output (a)")
        }
        (C::Parameter, V::Fixed | V::Tunable) => Ok(Some(EXACT)),
        (C::CalculatedParameter, V::Fixed | V::Tunable) => Ok(Some(CALC)),
        (C::Parameter | C::CalculatedParameter, V::Discrete | V::Continuous) => {
            Err("a parameter must be fixed or tunable (f)")
        }
        (C::Input, V::Constant) => Err("an input cannot be constant (b)"),
        (C::Input, V::Fixed | V::Tunable) => Err("an input that is fixed or tunable is a parameter (d)"),
        (C::Input, V::Discrete | V::Continuous) => Ok(None),
        (C::Output | C::Local, V::Constant) => Ok(Some(EXACT)),
        (C::Output, V::Fixed | V::Tunable) => Err("a fixed or tunable output is a calculatedParameter (e)"),
        (C::Local, V::Fixed | V::Tunable) => Ok(Some(CALC)),
        (C::Output | C::Local, V::Discrete | V::Continuous) => Ok(Some(ANY)),
    }
}

/// The variability a declaration gets when it names none.
pub fn default_variability(c: Causality, t: VarType) -> Variability {
    match c {
        Causality::Parameter | Causality::CalculatedParameter => Variability::Fixed,
        Causality::Independent => Variability::Continuous,
        _ if t == VarType::Real => Variability::Continuous,
        _ => Variability::Discrete,
    }
}

/// Whether a start value is required (true) or forbidden (false): required for inputs and
/// for `initial` exact/approx, forbidden for calculated and for the independent variable.
pub fn start_required(c: Causality, initial: Option<Initial>) -> bool {
    match (c, initial) {
        (Causality::Input, _) => true,
        (Causality::Independent, _) => false,
        (_, Some(Initial::Exact | Initial::Approx)) => true,
        _ => false,
    }
}

/// The attribute spelling of a causality.
pub fn causality_name(c: Causality) -> &'static str {
    match c {
        Causality::Parameter => "parameter",
        Causality::CalculatedParameter => "calculatedParameter",
        Causality::Input => "input",
        Causality::Output => "output",
        Causality::Local => "local",
        Causality::Independent => "independent",
    }
}

/// The attribute spelling of a variability.
pub fn variability_name(v: Variability) -> &'static str {
    match v {
        Variability::Constant => "constant",
        Variability::Fixed => "fixed",
        Variability::Tunable => "tunable",
        Variability::Discrete => "discrete",
        Variability::Continuous => "continuous",
    }
}

/// The attribute spelling of an initial.
pub fn initial_name(i: Initial) -> &'static str {
    match i {
        Initial::Exact => "exact",
        Initial::Approx => "approx",
        Initial::Calculated => "calculated",
    }
}

/// The element name of a type.
pub fn type_name(t: VarType) -> &'static str {
    match t {
        VarType::Real => "Real",
        VarType::Integer => "Integer",
        VarType::Boolean => "Boolean",
        VarType::String => "String",
    }
}
