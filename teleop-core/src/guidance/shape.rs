//! The implicit surfaces `phi(x) = 0` of the virtual walls, with analytic gradients.
//!
//! Every shape is a convex *solid* `{ phi <= 0 }` and `phi` is its exact signed distance
//! function (SDF): negative inside, the distance to the surface outside, `|grad phi| = 1`
//! wherever it is differentiable. That choice is the paper's `f(x, y, z) = const` with
//! `f` a distance (the cylinder's `f = |x_perp|` rather than `|x_perp|^2`), so the gradient
//! never vanishes where a force is needed, the paper's first-order distance `dr` is the exact
//! distance, and the closest surface point is `x - phi grad phi` for every shape. The force
//! law itself ([`super::law::wall_force`]) takes any `f`, with any gradient length.
//!
//! Which side of the surface is allowed (inside the solid, or kept out of it) belongs to the
//! wall ([`super::law::Side`]), not to the shape.
//!
//! Points where the gradient is undefined (a cylinder's axis, a sphere's centre, a box's
//! medial planes) get a fixed, documented direction, never a NaN.

use super::ray::Interval;
use super::WallError;
use crate::math::real::{abs, atan2, sqrt};
use crate::math::{so3_exp, Mat3, Vec3};
use serde::Deserialize;

/// Below this distance (m) from a cylinder's axis or a sphere's centre the radial direction
/// is meaningless and the fallback direction is used.
const DEGENERATE: f64 = 1e-12;

crate::coded! {
    /// The kind of a wall shape, with the integer code of the FMU parameter `wall.shape`
    /// (`0` means no wall and has no kind) and the name of the wall JSON's `shape`.
    #[derive(Deserialize)]
    #[serde(rename_all = "snake_case")]
    pub enum ShapeKind {
        Cylinder = 1, "cylinder", "an infinite circular cylinder about an axis (inside allowed)";
        CircularArea = 2, "circular_area",
            "the paper's circular working area: the semi-infinite cylinder standing on a disc in a plane";
        Sphere = 3, "sphere", "a ball";
        HalfSpace = 4, "half_space", "a half-space bounded by a plane (the solid is behind the normal)";
        Box = 5, "box", "an oriented box";
        Line = 6, "line", "guidance: a line segment through center along axis, radius long each way";
        CircularPath = 7, "circular_path", "guidance: a circle of radius about center in the plane normal to axis";
        Plane = 8, "plane", "guidance: the plane through center normal to axis";
        Disc = 9, "disc", "guidance: the disc of radius about center in the plane normal to axis";
    }
}

impl ShapeKind {
    /// The FMU code of "no wall".
    pub const NONE_CODE: i32 = 0;

    /// The kind of an FMU code: `Ok(None)` for 0 (no wall), an error for an unknown code.
    pub fn from_fmu_code(code: i32) -> Result<Option<ShapeKind>, WallError> {
        match code {
            Self::NONE_CODE => Ok(None),
            _ => ShapeKind::from_code(code).map(Some).ok_or(WallError::UnknownShapeCode(code)),
        }
    }
}

impl ShapeKind {
    /// A guidance fixture (codes 6 to 9): a thin set the stick is attracted to.
    pub fn is_guide(self) -> bool {
        matches!(self, ShapeKind::Line | ShapeKind::CircularPath | ShapeKind::Plane | ShapeKind::Disc)
    }
}

/// A level function and its gradient at one point.
///
/// From [`Shape::level`]: the signed distance (negative inside the solid, m) and its unit
/// gradient, pointing out of the solid. Other producers (a wall's signed violation, the
/// master-side level `phi_m` with gradient `G_p^T grad_s`) say what theirs mean.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Level {
    /// `phi(x)`, zero on the surface.
    pub phi: f64,
    /// `grad phi(x)`.
    pub grad: Vec3,
}

/// A convex solid given by its exact signed distance function.
///
/// Build shapes with the constructors, which check the numbers and normalise the directions;
/// the variants' fields are public for reading, and a hand-built variant must keep the
/// invariants stated on them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// The infinite solid cylinder `|x_perp| <= radius` about the line through `center`
    /// along `axis`; `phi = |x_perp| - radius`.
    Cylinder {
        /// A point of the axis, m.
        center: Vec3,
        /// Unit direction of the axis.
        axis: Vec3,
        /// Radius, m (> 0).
        radius: f64,
    },
    /// The semi-infinite solid cylinder over the disc of `radius` about `center` in the
    /// plane with unit `normal`: `|x_perp| <= radius` and `normal . (x - center) >= 0`.
    /// `phi` is the exact distance in the meridian half-plane (the 2-D quadrant SDF of
    /// `(|x_perp| - radius, -normal . (x - center))`), so the rim is rounded outside.
    CircularArea {
        /// Centre of the disc, m.
        center: Vec3,
        /// Unit normal of the plane, pointing into the allowed side (up from the floor).
        normal: Vec3,
        /// Radius of the circle, m (> 0).
        radius: f64,
    },
    /// The ball `|x - center| <= radius`; `phi = |x - center| - radius`.
    Sphere {
        /// Centre, m.
        center: Vec3,
        /// Radius, m (> 0).
        radius: f64,
    },
    /// The half-space `normal . (x - point) <= 0` (the solid lies behind the unit normal);
    /// `phi = normal . (x - point)`.
    HalfSpace {
        /// A point of the bounding plane, m.
        point: Vec3,
        /// Unit normal, pointing out of the solid.
        normal: Vec3,
    },
    /// The box `|axes^T (x - center)|_i <= half_i`, exact SDF: outside, the distance to the
    /// nearest point of the box; inside, minus the distance to the nearest face.
    Box {
        /// Centre, m.
        center: Vec3,
        /// Half-extents along the box's own axes, m (each > 0).
        half: Vec3,
        /// Rotation whose columns are the box's axes in the wall's frame.
        axes: Mat3,
    },
    /// Guidance: the segment of half-length `half_length` about `center` along `axis`;
    /// `phi` is the (unsigned) distance to it.
    Segment {
        /// Midpoint, m.
        center: Vec3,
        /// Unit direction.
        axis: Vec3,
        /// Half-length, m (> 0).
        half_length: f64,
    },
    /// Guidance: the circle of `radius` about `center` in the plane with unit `normal`;
    /// `phi` is the distance to the circle.
    CirclePath {
        /// Centre, m.
        center: Vec3,
        /// Unit normal of the circle's plane.
        normal: Vec3,
        /// Radius, m (> 0).
        radius: f64,
    },
    /// Guidance: the plane through `point` with unit `normal`; `phi` is the distance to it.
    Plane {
        /// A point of the plane, m.
        point: Vec3,
        /// Unit normal.
        normal: Vec3,
    },
    /// Guidance: the disc of `radius` about `center` in the plane with unit `normal`; `phi`
    /// is the distance to it.
    Disc {
        /// Centre, m.
        center: Vec3,
        /// Unit normal.
        normal: Vec3,
        /// Radius, m (> 0).
        radius: f64,
    },
}

/// The level of a guide at `x` whose nearest point is `q`: the distance and the unit
/// direction away from the guide (`fallback` on the guide itself).
fn guide_level(x: &Vec3, q: Vec3, fallback: Vec3) -> Level {
    let d = x - q;
    let r = sqrt(d.dot(&d));
    let grad = if r > DEGENERATE { d / r } else { fallback };
    Level { phi: r, grad }
}

/// `v / |v|`, or an error for a zero or non-finite `v`.
fn unit(v: &Vec3) -> Result<Vec3, WallError> {
    let n = sqrt(v.dot(v));
    if n.is_finite() && n > 0.0 {
        Ok(v / n)
    } else {
        Err(WallError::BadAxis)
    }
}

fn finite_point(p: &Vec3) -> Result<Vec3, WallError> {
    if p.iter().all(|c| c.is_finite()) {
        Ok(*p)
    } else {
        Err(WallError::NonFinite)
    }
}

fn positive_length(r: f64) -> Result<f64, WallError> {
    if r.is_finite() && r > 0.0 {
        Ok(r)
    } else {
        Err(WallError::BadSize)
    }
}

/// A unit vector perpendicular to the unit vector `a`, fixed for a given `a`: the radial
/// direction used on a cylinder's axis.
fn any_perpendicular(a: &Vec3) -> Vec3 {
    // Cross with the coordinate axis least aligned with `a`, so the result is well scaled.
    let e = if abs(a.x) <= abs(a.y) && abs(a.x) <= abs(a.z) {
        Vec3::x()
    } else if abs(a.y) <= abs(a.z) {
        Vec3::y()
    } else {
        Vec3::z()
    };
    let p = a.cross(&e);
    p / sqrt(p.dot(&p))
}

/// The radial part of `d` off the unit axis `a`: its length and unit direction (the fixed
/// [`any_perpendicular`] on the axis).
fn radial(d: &Vec3, a: &Vec3) -> (f64, Vec3) {
    let perp = d - a * a.dot(d);
    let rho = sqrt(perp.dot(&perp));
    if rho > DEGENERATE {
        (rho, perp / rho)
    } else {
        (rho, any_perpendicular(a))
    }
}

/// `{ t : |radial part of m + t d off the unit axis a| <= r }`: a line in a cylinder.
fn radial_ball(m: &Vec3, d: &Vec3, a: &Vec3, r: f64) -> Interval {
    Interval::ball(&(m - a * a.dot(m)), &(d - a * a.dot(d)), r)
}

/// Exact SDF of the negative orthant `{ q <= 0 }` in `N` dimensions and its gradient.
/// Outside: `|max(q, 0)|`; inside: `max_i q_i` (ties go to the first index).
fn orthant_sdf<const N: usize>(q: &[f64; N]) -> (f64, [f64; N]) {
    let mut g = [0.0; N];
    let mut out2 = 0.0;
    for &qi in q {
        let m = qi.max(0.0);
        out2 += m * m;
    }
    if out2 > 0.0 {
        let len = sqrt(out2);
        for (gi, &qi) in g.iter_mut().zip(q) {
            *gi = qi.max(0.0) / len;
        }
        (len, g)
    } else {
        let mut k = 0;
        for i in 1..N {
            if q[i] > q[k] {
                k = i;
            }
        }
        g[k] = 1.0;
        (q[k], g)
    }
}

/// The rotation vector that turns `+z` onto the unit vector `a` by the shortest arc (a half
/// turn about `x` for `a = -z`).
pub(crate) fn rotation_vector_z_to(a: &Vec3) -> Vec3 {
    let k = Vec3::z().cross(a);
    let s = sqrt(k.dot(&k));
    let c = a.z;
    if s > DEGENERATE {
        k * (atan2(s, c) / s)
    } else if c > 0.0 {
        Vec3::zeros()
    } else {
        Vec3::new(core::f64::consts::PI, 0.0, 0.0)
    }
}

impl Shape {
    /// A cylinder of `radius` about the line through `center` along `axis` (any length).
    pub fn cylinder(center: Vec3, axis: Vec3, radius: f64) -> Result<Shape, WallError> {
        Ok(Shape::Cylinder { center: finite_point(&center)?, axis: unit(&axis)?, radius: positive_length(radius)? })
    }

    /// The circular working area: the disc of `radius` about `center` in the plane with
    /// normal `normal` (any length), extended along the normal.
    pub fn circular_area(center: Vec3, normal: Vec3, radius: f64) -> Result<Shape, WallError> {
        Ok(Shape::CircularArea {
            center: finite_point(&center)?,
            normal: unit(&normal)?,
            radius: positive_length(radius)?,
        })
    }

    /// A ball.
    pub fn sphere(center: Vec3, radius: f64) -> Result<Shape, WallError> {
        Ok(Shape::Sphere { center: finite_point(&center)?, radius: positive_length(radius)? })
    }

    /// The half-space behind the plane through `point` with normal `normal` (any length).
    pub fn half_space(point: Vec3, normal: Vec3) -> Result<Shape, WallError> {
        Ok(Shape::HalfSpace { point: finite_point(&point)?, normal: unit(&normal)? })
    }

    /// A box of half-extents `half`, turned by the rotation vector `rotation` (axis times
    /// angle, rad; zero for an axis-aligned box).
    pub fn cuboid(center: Vec3, half: Vec3, rotation: Vec3) -> Result<Shape, WallError> {
        let half = Vec3::new(positive_length(half.x)?, positive_length(half.y)?, positive_length(half.z)?);
        let axes = *so3_exp(&finite_point(&rotation)?).matrix();
        Ok(Shape::Box { center: finite_point(&center)?, half, axes })
    }

    /// Guidance: the line segment of half-length `half_length` about `center` along `axis`.
    pub fn line(center: Vec3, axis: Vec3, half_length: f64) -> Result<Shape, WallError> {
        Ok(Shape::Segment {
            center: finite_point(&center)?,
            axis: unit(&axis)?,
            half_length: positive_length(half_length)?,
        })
    }

    /// Guidance: the circle of `radius` about `center` in the plane normal to `normal`.
    pub fn circular_path(center: Vec3, normal: Vec3, radius: f64) -> Result<Shape, WallError> {
        Ok(Shape::CirclePath {
            center: finite_point(&center)?,
            normal: unit(&normal)?,
            radius: positive_length(radius)?,
        })
    }

    /// Guidance: the plane through `point` normal to `normal`.
    pub fn plane(point: Vec3, normal: Vec3) -> Result<Shape, WallError> {
        Ok(Shape::Plane { point: finite_point(&point)?, normal: unit(&normal)? })
    }

    /// Guidance: the disc of `radius` about `center` in the plane normal to `normal`.
    pub fn disc(center: Vec3, normal: Vec3, radius: f64) -> Result<Shape, WallError> {
        Ok(Shape::Disc { center: finite_point(&center)?, normal: unit(&normal)?, radius: positive_length(radius)? })
    }

    /// A guidance fixture: a thin set (a segment, circle, plane or disc) rather than a solid.
    pub fn is_guide(&self) -> bool {
        self.kind().is_guide()
    }

    /// The part of `v` along a guide at its point `at`: on the segment's axis, the circle's
    /// tangent, in the plane or disc. For the solids, the part in the tangent plane of the
    /// level surface through `at`.
    pub fn tangential(&self, at: &Vec3, v: &Vec3) -> Vec3 {
        match self {
            Shape::Segment { axis, .. } => axis * axis.dot(v),
            Shape::CirclePath { center, normal, .. } => {
                let (_, e) = radial(&(at - center), normal);
                let t = normal.cross(&e);
                t * t.dot(v)
            }
            Shape::Plane { normal, .. } | Shape::Disc { normal, .. } => v - normal * normal.dot(v),
            _ => {
                let n = self.level(at).grad;
                v - n * n.dot(v)
            }
        }
    }

    /// The kind (and FMU code) of this shape.
    pub fn kind(&self) -> ShapeKind {
        match self {
            Shape::Cylinder { .. } => ShapeKind::Cylinder,
            Shape::CircularArea { .. } => ShapeKind::CircularArea,
            Shape::Sphere { .. } => ShapeKind::Sphere,
            Shape::HalfSpace { .. } => ShapeKind::HalfSpace,
            Shape::Box { .. } => ShapeKind::Box,
            Shape::Segment { .. } => ShapeKind::Line,
            Shape::CirclePath { .. } => ShapeKind::CircularPath,
            Shape::Plane { .. } => ShapeKind::Plane,
            Shape::Disc { .. } => ShapeKind::Disc,
        }
    }

    /// Signed distance and gradient at `x`.
    ///
    /// Fallback directions where the gradient is undefined: on a cylinder's (or the circular
    /// area's) axis a fixed perpendicular of the axis; at a sphere's centre `+z`; on a box's
    /// medial planes the first of the tied axes, and a zero coordinate counts as positive.
    pub fn level(&self, x: &Vec3) -> Level {
        match self {
            Shape::Cylinder { center, axis, radius } => {
                let (rho, e) = radial(&(x - center), axis);
                Level { phi: rho - radius, grad: e }
            }
            Shape::CircularArea { center, normal, radius } => {
                let d = x - center;
                let (rho, e) = radial(&d, normal);
                let (phi, g) = orthant_sdf(&[rho - radius, -normal.dot(&d)]);
                Level { phi, grad: e * g[0] - normal * g[1] }
            }
            Shape::Sphere { center, radius } => {
                let d = x - center;
                let r = sqrt(d.dot(&d));
                let grad = if r > DEGENERATE { d / r } else { Vec3::z() };
                Level { phi: r - radius, grad }
            }
            Shape::HalfSpace { point, normal } => Level { phi: normal.dot(&(x - point)), grad: *normal },
            Shape::Box { center, half, axes } => {
                let l = axes.transpose() * (x - center);
                let sign = l.map(|c| if c < 0.0 { -1.0 } else { 1.0 });
                let q = [abs(l.x) - half.x, abs(l.y) - half.y, abs(l.z) - half.z];
                let (phi, g) = orthant_sdf(&q);
                let g_local = Vec3::new(g[0] * sign.x, g[1] * sign.y, g[2] * sign.z);
                Level { phi, grad: axes * g_local }
            }
            Shape::Segment { center, axis, half_length } => {
                let t = axis.dot(&(x - center)).clamp(-half_length, *half_length);
                guide_level(x, center + axis * t, any_perpendicular(axis))
            }
            Shape::CirclePath { center, normal, radius } => {
                let (_, e) = radial(&(x - center), normal);
                guide_level(x, center + e * *radius, e)
            }
            Shape::Plane { point, normal } => {
                let h = normal.dot(&(x - point));
                Level { phi: abs(h), grad: if h < 0.0 { -normal } else { *normal } }
            }
            Shape::Disc { center, normal, radius } => {
                let d = x - center;
                let (rho, e) = radial(&d, normal);
                guide_level(x, center + e * rho.min(*radius), *normal)
            }
        }
    }

    /// The closest point of the surface to `x` (`x - phi grad phi`, exact for these SDFs).
    pub fn closest_surface_point(&self, x: &Vec3) -> Vec3 {
        let l = self.level(x);
        x - l.grad * l.phi
    }

    /// The parameters `t` at which the line `p + t d` lies in the solid.
    pub fn line_interval(&self, p: &Vec3, d: &Vec3) -> Interval {
        match self {
            Shape::Cylinder { center, axis, radius } => radial_ball(&(p - center), d, axis, *radius),
            Shape::CircularArea { center, normal, radius } => {
                let m = p - center;
                radial_ball(&m, d, normal, *radius).intersect(&Interval::linear(-normal.dot(&m), -normal.dot(d)))
            }
            Shape::Sphere { center, radius } => Interval::ball(&(p - center), d, *radius),
            Shape::HalfSpace { point, normal } => Interval::linear(normal.dot(&(p - point)), normal.dot(d)),
            Shape::Box { center, half, axes } => {
                let l = axes.transpose() * (p - center);
                let e = axes.transpose() * d;
                let mut i = Interval::ALL;
                for k in 0..3 {
                    i = i
                        .intersect(&Interval::linear(l[k] - half[k], e[k]))
                        .intersect(&Interval::linear(-l[k] - half[k], -e[k]));
                }
                i
            }
            // A thin set has no interior a sweep could enter: guides are never obstacles.
            Shape::Segment { .. } | Shape::CirclePath { .. } | Shape::Plane { .. } | Shape::Disc { .. } => {
                Interval::EMPTY
            }
        }
    }
}
