//! Why a chain's data was refused.

use core::fmt;

/// What is wrong with one link's inertial data.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum InertiaError {
    /// Mass not finite or not strictly positive, kg.
    Mass(f64),
    /// A centre-of-mass or inertia entry is NaN or infinite.
    NonFinite,
    /// The inertia tensor is not symmetric: the largest `|I_jk - I_kj|`, kg·m².
    Asymmetric(f64),
    /// The inertia tensor has an eigenvalue `<= 0` (eigenvalues in ascending order, kg·m²).
    NotPositiveDefinite([f64; 3]),
    /// The principal moments (ascending, kg·m²) break `I_1 + I_2 >= I_3`: no body has them.
    TriangleInequality([f64; 3]),
}

impl fmt::Display for InertiaError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            InertiaError::Mass(m) => write!(f, "mass must be finite and > 0 kg, got {m}"),
            InertiaError::NonFinite => write!(f, "centre of mass or inertia has a NaN/inf entry"),
            InertiaError::Asymmetric(d) => {
                write!(f, "inertia tensor is not symmetric (|I_jk - I_kj| up to {d:e} kg m^2)")
            }
            InertiaError::NotPositiveDefinite(e) => write!(
                f,
                "inertia tensor is not positive definite (eigenvalues {:e}, {:e}, {:e} kg m^2)",
                e[0], e[1], e[2]
            ),
            InertiaError::TriangleInequality(e) => write!(
                f,
                "principal moments {:e}, {:e}, {:e} kg m^2 break the triangle inequality \
                 I1 + I2 >= I3",
                e[0], e[1], e[2]
            ),
        }
    }
}

/// Why a chain (kinematics + inertias + armature + gravity) was refused.
#[derive(Clone, Debug, PartialEq)]
pub enum DynamicsError {
    /// The JSON text does not parse into the expected structure.
    #[cfg(feature = "std")]
    Json(String),
    /// The file has a different number of links than the chain type `Chain<N>` expects.
    LinkCount {
        /// `N`.
        expected: usize,
        /// Entries in the file.
        found: usize,
    },
    /// Link `link` (1-based) has bad inertial data.
    Link {
        /// 1-based link number.
        link: usize,
        /// What is wrong.
        error: InertiaError,
    },
    /// Joint `joint` (1-based) has an armature that is negative or not finite.
    Armature {
        /// 1-based joint number.
        joint: usize,
        /// The value given, kg·m² (kg for a prismatic joint).
        value: f64,
    },
    /// The gravity vector has a NaN or infinite entry.
    Gravity,
    /// A DH parameter or the tool position is NaN or infinite.
    Kinematics,
    /// The tool rotation is not a rotation: the largest entry of `|R R^T - I|`, or a negative
    /// determinant.
    ToolRotation(f64),
}

impl fmt::Display for DynamicsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            #[cfg(feature = "std")]
            DynamicsError::Json(e) => write!(f, "chain file: {e}"),
            DynamicsError::LinkCount { expected, found } => {
                write!(f, "chain file has {found} links, this chain needs {expected}")
            }
            DynamicsError::Link { link, error } => write!(f, "link {link}: {error}"),
            DynamicsError::Armature { joint, value } => {
                write!(f, "joint {joint}: armature must be finite and >= 0, got {value}")
            }
            DynamicsError::Gravity => write!(f, "gravity vector has a NaN/inf entry"),
            DynamicsError::Kinematics => write!(f, "a DH parameter or the tool is NaN/inf"),
            DynamicsError::ToolRotation(d) => {
                write!(f, "tool rotation is not a proper rotation (deviation {d:e})")
            }
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for DynamicsError {}

#[cfg(feature = "std")]
impl From<serde_json::Error> for DynamicsError {
    fn from(e: serde_json::Error) -> Self {
        DynamicsError::Json(e.to_string())
    }
}
