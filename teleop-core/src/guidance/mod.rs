//! Virtual guidance (paper §5): virtual walls as implicit surfaces, the paper's force law, and
//! their rendering on the master through the inverse `G_p` map.
//!
//! - [`shape`]: the surfaces, as exact signed distance functions with analytic gradients:
//!   cylinder, the paper's circular working area, sphere, half-space, box. FMU codes of
//!   `wall.shape`: 0 none, 1 cylinder, 2 circular area in a plane, 3 sphere, 4 half-space,
//!   5 box, and the guidance fixtures 6 line segment, 7 circular path, 8 plane, 9 planar disc
//!   ([`ShapeKind::code`]).
//! - [`law`]: `F = K1 dphi/|grad phi|^2 grad phi + K2 V grad phi/|grad phi|` with its signs.
//! - [`wall`]: one wall in the slave's workspace, rendered on the master with
//!   `grad_m phi = G_p^T grad_s phi` and the master's velocity.
//! - [`set`]: up to [`MAX_WALLS`] walls; total force, contact, deepest penetration.
//! - [`proxy`]: the god-object variant that does not pop through thin walls, and the point
//!   the slave-side constraint gives the slave ([`set`]'s module documentation).
//! - [`approach`]: the slave's target brought to the proxy without a step.
//! - [`passivity`]: the Colgate–Schenkel bound `b > K1 T/2 + |K2|`, the damping `b` at the stick.
//! - [`observer`]: the energy the walls put into the stick (a passivity observer).
//! - [`spec`]: the walls as JSON and as the FMU's `wall.*` parameters.
//!
//! # The paper's two experiments
//!
//! Both are in the slave's workspace with `G_p = 1` (`data/walls/`):
//! - a cylinder of 20 mm diameter, allowed inside, its axis vertical through the slave's home
//!   `(x, y) = (0.357, 0.0)` m;
//! - "a circle of 40 mm diameter and z = 160 mm". We read the plane `z = 0.160` m as the
//!   floor, the work surface under the tool (home is at `z = 0.182` m, tool pointing down),
//!   and the circle as the working area on it: the tool must stay inside the vertical
//!   cylinder over the circle *and* above the floor. That is one convex region, the
//!   semi-infinite cylinder [`Shape::CircularArea`], whose exact SDF rounds the rim; the
//!   same region could be composed from a cylinder (allowed inside) and a half-space (kept
//!   out), which would add the two forces at the rim instead.
//!
//! # Ticks
//!
//! [`WallSet::render`] is a pure function of the master stick's position and velocity, the
//! map and the previous [`ProxyState`]; it returns a small `Copy` [`GuidanceOutput`] and
//! allocates nothing. [`WallSet::evaluate`] keeps the proxy state in the set.
//!
//! # Example
//!
//! The paper's cylinder (`data/walls/paper_cylinder.json`: radius 10 mm about the slave's
//! home, `K1` = 1000 N/m) on the controller; the stick pulled 15 mm out along x takes the
//! mapped tool point 5 mm beyond the wall, which pushes back with `K1 · 5 mm` = 5 N:
//!
//! ```
//! use teleop_core::guidance::spec::{WallSetSpec, PAPER_CYLINDER_JSON};
//! use teleop_core::params::defaults;
//! use teleop_core::{Controller, TickInputs};
//!
//! let mut ctl = Controller::from_defaults();
//! let cylinder = WallSetSpec::from_json(PAPER_CYLINDER_JSON).expect("the shipped wall file parses");
//! ctl.set_walls(cylinder.walls.as_slice()).expect("the paper's wall is valid");
//! let slave_home = ctl.slave().home_joints().expect("the shipped home is reachable");
//! let mut inputs = TickInputs {
//!     master_q: defaults::master_arm().home,
//!     slave_theta: ctl.slave().five_bar().actuators_from_joints(&slave_home.q),
//!     enable: true,
//!     ..TickInputs::default()
//! };
//! assert!(!ctl.step(&inputs).wall_contact); // anchored at home, on the cylinder's axis
//!
//! inputs.master_q[2] += 0.015; // d3: at home the prismatic joint points along x
//! let out = ctl.step(&inputs);
//! assert!(out.wall_contact);
//! assert!((out.wall_penetration - 0.005).abs() < 1e-6);
//! assert!((out.wall_f[0] + 5.0).abs() < 1e-3 && out.wall_f[1].abs() < 1e-3 && out.wall_f[2].abs() < 1e-3);
//! ```

pub mod approach;
pub mod law;
pub mod observer;
pub mod passivity;
pub mod proxy;
pub mod ray;
pub mod set;
pub mod shape;
pub mod spec;
pub mod wall;

pub use approach::Approach;
pub use law::{wall_force, Side, WallForce, WallGains};
pub use observer::WallEnergy;
pub use passivity::{max_passive_k1, passivity_margin, stick_damping, stick_damping_exceeds, PassivityReport};
pub use proxy::ProxyState;
pub use set::{ConstrainedTarget, GuidanceOutput, WallSet, MAX_WALLS};
pub use shape::{Level, Shape, ShapeKind};
pub use spec::{DesignPoint, WallSetSpec, WallSpec, WallSpecList};
pub use wall::{GuideGains, Wall, WallContact};

/// Why a wall could not be built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WallError {
    /// An axis or normal is zero or not finite.
    BadAxis,
    /// A radius or half-extent is not a positive finite length.
    BadSize,
    /// A centre or rotation has a non-finite component.
    NonFinite,
    /// `K1` or `K2` is negative or not finite.
    BadGain,
    /// More than [`MAX_WALLS`] walls.
    TooManyWalls,
    /// A `wall.shape` code that is not 0..=9.
    UnknownShapeCode(i32),
    /// A guidance fixture (a line, circle, plane or disc) given as an obstacle: guides attract.
    GuideKeptOut,
}

impl core::fmt::Display for WallError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            WallError::BadAxis => write!(f, "wall axis or normal is zero or not finite"),
            WallError::BadSize => write!(f, "wall radius or half-extent must be positive"),
            WallError::NonFinite => write!(f, "wall centre or rotation is not finite"),
            WallError::BadGain => write!(f, "wall gains K1, K2 must be finite and >= 0"),
            WallError::TooManyWalls => write!(f, "more than {MAX_WALLS} walls"),
            WallError::UnknownShapeCode(c) => write!(f, "unknown wall.shape code {c}"),
            WallError::GuideKeptOut => {
                write!(f, "a guidance fixture (line, circular path, plane, disc) must be allowed inside (it attracts)")
            }
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for WallError {}
