//! Wall parameters as data: the JSON form ([`WallSpec`], [`WallSetSpec`]) and the FMU's
//! `wall.*` parameters ([`WallSpec::from_fmu`]).
//!
//! A wall in JSON (slave base frame, SI):
//!
//! ```json
//! { "shape": "cylinder", "center": [0.357, 0.0, 0.182], "axis": [0, 0, 1], "radius": 0.010,
//!   "allowed": "inside", "k1": 1000.0, "k2": 1.0, "one_sided_damping": true, "proxy": false }
//! ```
//!
//! `shape` is one of `cylinder`, `circular_area`, `sphere`, `half_space`, `box` (solids) or
//! `line`, `circular_path`, `plane`, `disc` (guidance fixtures); `allowed` is `inside` or
//! `outside` (keep out; a guide must be `inside`: on it). Per shape: `center` is a point of
//! the axis (cylinder), the disc's centre (circular area, circular path, disc), the centre
//! (sphere, box), a point of the plane (half-space, plane) or the segment's midpoint (line);
//! `axis` is the cylinder's axis, the line's direction, the plane's normal (circular area:
//! pointing to the allowed side of the floor; half-space: pointing out of the solid), unused
//! otherwise (default `[0, 0, 1]`); `radius` for cylinder, circular area, sphere, circular
//! path and disc, and the line's half-length; `half_extents` and `rotation` (a rotation
//! vector, rad, default zero) for the box. `k1` is N per metre of master-side penetration
//! (across a guide), `k2` N·s/m; `one_sided_damping` defaults to true, `proxy` to false
//! (guides always use it). Guides only: `k1_along` (N/m, default 0) and `speed_limit` (m/s,
//! default 0: none), the stiffness and the proxy's largest speed along the fixture.

use super::law::{Side, WallGains};
use super::set::{WallSet, MAX_WALLS};
use super::shape::{rotation_vector_z_to, Shape, ShapeKind};
use super::wall::{GuideGains, Wall};
use super::WallError;
use crate::math::Vec3;
use core::fmt;
use serde::de::{Error as _, IgnoredAny, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer};

/// The shipped wall set of the paper's cylinder experiment (`data/walls/paper_cylinder.json`).
pub const PAPER_CYLINDER_JSON: &str = include_str!("../../data/walls/paper_cylinder.json");
/// The shipped wall set of the paper's circle experiment (`data/walls/paper_circle.json`).
pub const PAPER_CIRCLE_JSON: &str = include_str!("../../data/walls/paper_circle.json");

fn up() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}

fn yes() -> bool {
    true
}

/// One wall as data (see the module documentation for the fields' meaning per shape).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    /// The kind of surface.
    pub shape: ShapeKind,
    /// Centre / point of the axis / point of the plane, slave frame, m.
    pub center: [f64; 3],
    /// Axis or normal (any non-zero length).
    #[serde(default = "up")]
    pub axis: [f64; 3],
    /// Radius, m (cylinder, circular area, sphere).
    #[serde(default)]
    pub radius: f64,
    /// Half-extents, m (box).
    #[serde(default)]
    pub half_extents: [f64; 3],
    /// Rotation vector of the box's axes, rad (box).
    #[serde(default)]
    pub rotation: [f64; 3],
    /// The allowed side.
    pub allowed: Side,
    /// `K1`, N/m of master-side penetration.
    pub k1: f64,
    /// `K2`, N·s/m.
    pub k2: f64,
    /// Damp only while the stick moves deeper.
    #[serde(default = "yes")]
    pub one_sided_damping: bool,
    /// Render through the proxy (god object).
    #[serde(default)]
    pub proxy: bool,
    /// A guide's stiffness along it, N/m.
    #[serde(default)]
    pub k1_along: f64,
    /// A guide's speed limit along it, m/s (0: none).
    #[serde(default)]
    pub speed_limit: f64,
}

impl WallSpec {
    /// The wall this spec describes, checked.
    pub fn wall(&self) -> Result<Wall, WallError> {
        let c = Vec3::from(self.center);
        let a = Vec3::from(self.axis);
        let shape = match self.shape {
            ShapeKind::Cylinder => Shape::cylinder(c, a, self.radius)?,
            ShapeKind::CircularArea => Shape::circular_area(c, a, self.radius)?,
            ShapeKind::Sphere => Shape::sphere(c, self.radius)?,
            ShapeKind::HalfSpace => Shape::half_space(c, a)?,
            ShapeKind::Box => Shape::cuboid(c, Vec3::from(self.half_extents), Vec3::from(self.rotation))?,
            ShapeKind::Line => Shape::line(c, a, self.radius)?,
            ShapeKind::CircularPath => Shape::circular_path(c, a, self.radius)?,
            ShapeKind::Plane => Shape::plane(c, a)?,
            ShapeKind::Disc => Shape::disc(c, a, self.radius)?,
        };
        let gains = WallGains { k1: self.k1, k2: self.k2, one_sided_damping: self.one_sided_damping };
        let guide = GuideGains { k1_along: self.k1_along, speed_limit: self.speed_limit };
        Wall::new(shape, self.allowed, gains, self.proxy)?.with_guide(guide)
    }

    /// The wall of the FMU parameters `wall.shape`, `wall.center`, `wall.axis`,
    /// `wall.radius`, `wall.K1`, `wall.K2`; `Ok(None)` for shape 0 (no wall).
    ///
    /// The FMU has no side or size parameters beyond these, so: shapes 1, 2, 3 and 5 are
    /// working areas (allowed inside), shape 4 keeps the stick on the normal's side of the
    /// plane; the box (5) is a cube of half-size `radius` whose local `z` is `axis`; the
    /// guides (6 to 9) attract, free along (set `k1_along`, `speed_limit` on the result).
    /// Damping is one-sided, no proxy for the solids.
    pub fn from_fmu(
        shape: i32,
        center: [f64; 3],
        axis: [f64; 3],
        radius: f64,
        k1: f64,
        k2: f64,
    ) -> Result<Option<WallSpec>, WallError> {
        let Some(kind) = ShapeKind::from_fmu_code(shape)? else { return Ok(None) };
        let allowed = if kind == ShapeKind::HalfSpace { Side::Outside } else { Side::Inside };
        let rotation = if kind == ShapeKind::Box {
            let a = Vec3::from(axis);
            let n = crate::math::real::sqrt(a.dot(&a));
            if !(n > 0.0 && n.is_finite()) {
                return Err(WallError::BadAxis);
            }
            rotation_vector_z_to(&(a / n)).into()
        } else {
            [0.0; 3]
        };
        let spec = WallSpec {
            shape: kind,
            center,
            axis,
            radius,
            half_extents: [radius; 3],
            rotation,
            allowed,
            k1,
            k2,
            one_sided_damping: true,
            proxy: false,
            k1_along: 0.0,
            speed_limit: 0.0,
        };
        spec.wall()?;
        Ok(Some(spec))
    }
}

/// A fixed-capacity list of up to [`MAX_WALLS`] wall specs (a JSON array).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallSpecList {
    items: [WallSpec; MAX_WALLS],
    len: usize,
}

impl WallSpecList {
    /// Fills the unused slots; never visible through [`WallSpecList::as_slice`].
    const UNUSED: WallSpec = WallSpec {
        shape: ShapeKind::Sphere,
        center: [0.0; 3],
        axis: [0.0, 0.0, 1.0],
        radius: 0.0,
        half_extents: [0.0; 3],
        rotation: [0.0; 3],
        allowed: Side::Inside,
        k1: 0.0,
        k2: 0.0,
        one_sided_damping: true,
        proxy: false,
        k1_along: 0.0,
        speed_limit: 0.0,
    };

    /// No specs.
    pub const EMPTY: WallSpecList = WallSpecList { items: [WallSpecList::UNUSED; MAX_WALLS], len: 0 };

    /// The specs, in file order.
    pub fn as_slice(&self) -> &[WallSpec] {
        &self.items[..self.len]
    }

    /// Number of specs.
    pub fn len(&self) -> usize {
        self.len
    }

    /// No specs.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

impl<'de> Deserialize<'de> for WallSpecList {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct ListVisitor;
        impl<'de> Visitor<'de> for ListVisitor {
            type Value = WallSpecList;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, "an array of at most {MAX_WALLS} walls")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<WallSpecList, A::Error> {
                let mut list = WallSpecList::EMPTY;
                while let Some(w) = seq.next_element::<WallSpec>()? {
                    let Some(slot) = list.items.get_mut(list.len) else {
                        return Err(A::Error::invalid_length(list.len + 1, &self));
                    };
                    *slot = w;
                    list.len += 1;
                }
                Ok(list)
            }
        }
        d.deserialize_seq(ListVisitor)
    }
}

/// The device a wall set's gains were chosen for: period and physical damping, for the
/// passivity bound.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DesignPoint {
    /// Sample period `T`, s.
    pub ts: f64,
    /// Physical damping of the master at the stick `b`, N·s/m.
    pub b: f64,
}

/// A wall-set file: the walls and the device their gains were checked against.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallSetSpec {
    /// Free text for people editing the file.
    #[serde(default)]
    pub notes: IgnoredAny,
    /// The `G_p` of the experiment the file describes (the walls do not depend on it).
    #[serde(default)]
    pub gp: Option<f64>,
    /// The walls.
    pub walls: WallSpecList,
    /// The design point of the gains, if given.
    #[serde(default)]
    pub design: Option<DesignPoint>,
}

impl WallSetSpec {
    /// The wall set.
    pub fn build(&self) -> Result<WallSet, WallError> {
        WallSet::from_specs(self.walls.as_slice())
    }

    /// Parses a wall-set file.
    #[cfg(feature = "std")]
    pub fn from_json(json: &str) -> Result<WallSetSpec, serde_json::Error> {
        serde_json::from_str(json)
    }
}
