//! What the Chula III's tool can touch: up to [`MAX_OBJECTS`] solid primitives in the slave
//! base frame, each a penalty contact on the tool point with stiffness, damping and Coulomb
//! friction.
//!
//! For a tool point `x` moving with `v`, an object it penetrates by `delta` along the outward
//! normal `n` (the nearest face's) pushes with
//!
//! `F = f_n n - mu f_n v_t / sqrt(|v_t|^2 + v_slip^2)`, `f_n = max(0, k delta - b (v . n))`,
//!
//! `v_t` the velocity along the surface: the normal part never pulls (the damper lets go
//! when the tool leaves faster than the spring returns it), and the friction is Coulomb's,
//! smoothed below [`SLIP_SPEED`]. Its linear part ([`Environment::linearize`]), `K = k n n^T`
//! and `D = b n n^T + (mu f_n / sqrt(|v_t|^2 + v_slip^2)) (I - n n^T)` (the friction by its
//! secant), goes to the implicit integrator with the arm's, so a stiff table does not need
//! short steps.

use super::ModelError;
use teleop_core::math::{Mat3, Vec3};

/// Objects an [`Environment`] holds.
pub const MAX_OBJECTS: usize = 4;

/// Below this sliding speed (m/s) the friction is smoothed (a tool at rest on a surface is held
/// by a stiff viscous friction rather than a discontinuous one).
pub const SLIP_SPEED: f64 = 1e-3;

teleop_core::coded! {
    /// The shape of an object (`env[k].shape`; 0 is none).
    pub enum Primitive {
        Plane = 1, "plane", "the solid below a plane through center with normal axis (a table)";
        Box = 2, "box", "a box about center with edges size[1..3], its third edge along axis";
        Sphere = 3, "sphere", "a ball about center of radius size[1]";
        Cylinder = 4, "cylinder", "a solid cylinder about center along axis, radius size[1], length size[2]";
    }
}

/// One object and its contact law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Object {
    /// Its shape.
    pub shape: Primitive,
    /// Centre (a point of the plane), base frame, m.
    pub center: Vec3,
    /// Unit normal (plane) or axis (box's third edge, cylinder), base frame.
    pub axis: Vec3,
    /// Box edges; sphere radius; cylinder radius and length, m.
    pub size: [f64; 3],
    /// Contact stiffness `k`, N/m.
    pub stiffness: f64,
    /// Contact damping `b`, N·s/m.
    pub damping: f64,
    /// Coulomb friction coefficient `mu`.
    pub friction: f64,
}

/// The object's settings as the FMU and the data files give them.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ObjectSpec {
    /// 0 none, else a [`Primitive`] code.
    pub shape: i32,
    /// Centre, m.
    pub center: [f64; 3],
    /// Normal or axis (normalized on use).
    pub axis: [f64; 3],
    /// Sizes, m.
    pub size: [f64; 3],
    /// N/m.
    pub stiffness: f64,
    /// N·s/m.
    pub damping: f64,
    /// Coulomb coefficient.
    pub friction: f64,
}

/// Penetration of a point into an object.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Penetration {
    /// Depth below the nearest face, m (> 0).
    pub depth: f64,
    /// Unit normal out of the solid at that face.
    pub normal: Vec3,
}

/// The force of the environment on the tool point, and its linear part.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactForce {
    /// Force on the tool, base frame, N.
    pub force: Vec3,
    /// Some object pushes.
    pub active: bool,
    /// `K = -dF/dx`, N/m.
    pub stiffness: Mat3,
    /// `D = -dF/dv`, N·s/m.
    pub damping: Mat3,
}

impl ContactForce {
    /// No contact.
    pub fn none() -> ContactForce {
        ContactForce { force: Vec3::zeros(), active: false, stiffness: Mat3::zeros(), damping: Mat3::zeros() }
    }
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl ObjectSpec {
    /// The object, `None` for shape 0, or why the settings make none (named `env[index]`;
    /// only a refusal allocates).
    pub fn object(&self, index: usize) -> Result<Option<Object>, ModelError> {
        if self.shape == 0 {
            return Ok(None);
        }
        let bad = |why: String| Err(ModelError::Data(format!("env[{index}]: {why}")));
        let Some(shape) = Primitive::from_code(self.shape) else {
            return bad(format!(
                "shape must be 0 (none) or one of {}, got {}",
                teleop_core::codes::CodeList::<Primitive>::new(),
                self.shape
            ));
        };
        if !finite(&self.center) || !finite(&self.size) {
            return bad("center and size must be finite".into());
        }
        let axis = Vec3::from(self.axis);
        let n = axis.norm();
        if !(n.is_finite() && n > 1e-9) {
            return bad(format!("axis must be a finite non-zero vector, got {:?}", self.axis));
        }
        let sizes = match shape {
            Primitive::Plane => 0,
            Primitive::Sphere => 1,
            Primitive::Cylinder => 2,
            Primitive::Box => 3,
        };
        if let Some(i) = (0..sizes).find(|&i| self.size[i] <= 0.0) {
            return bad(format!("size[{}] must be > 0 for a {}, got {}", i + 1, shape.name(), self.size[i]));
        }
        for (name, v) in [("stiffness", self.stiffness), ("damping", self.damping), ("friction", self.friction)] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(format!("{name} must be finite and >= 0, got {v}"));
            }
        }
        Ok(Some(Object {
            shape,
            center: Vec3::from(self.center),
            axis: axis / n,
            size: self.size,
            stiffness: self.stiffness,
            damping: self.damping,
            friction: self.friction,
        }))
    }
}

/// Two unit vectors completing `z` (unit) to a right-handed frame.
fn completing(z: &Vec3) -> (Vec3, Vec3) {
    let helper = if z.x.abs() < 0.9 { Vec3::x() } else { Vec3::y() };
    let x = helper.cross(z).normalize().cross(z);
    (x, z.cross(&x))
}

impl Object {
    /// How deep `x` is inside the solid, if it is.
    pub fn penetration(&self, x: &Vec3) -> Option<Penetration> {
        let l = x - self.center;
        let inside = |depth: f64, normal: Vec3| (depth > 0.0).then_some(Penetration { depth, normal });
        match self.shape {
            Primitive::Plane => inside(-self.axis.dot(&l), self.axis),
            Primitive::Sphere => {
                let r = l.norm();
                let normal = if r > 1e-12 { l / r } else { Vec3::z() };
                inside(self.size[0] - r, normal)
            }
            Primitive::Cylinder => {
                let a = self.axis.dot(&l);
                let radial = l - self.axis * a;
                let rho = radial.norm();
                let (side, cap) = (self.size[0] - rho, 0.5 * self.size[1] - a.abs());
                if side <= 0.0 || cap <= 0.0 {
                    return None;
                }
                if side < cap {
                    inside(side, if rho > 1e-12 { radial / rho } else { completing(&self.axis).0 })
                } else {
                    inside(cap, self.axis * a.signum())
                }
            }
            Primitive::Box => {
                let (ex, ey) = completing(&self.axis);
                let axes = [ex, ey, self.axis];
                let mut best: Option<Penetration> = None;
                for (e, size) in axes.iter().zip(self.size) {
                    let c = e.dot(&l);
                    let depth = 0.5 * size - c.abs();
                    if depth <= 0.0 {
                        return None;
                    }
                    if best.is_none_or(|b| depth < b.depth) {
                        best = Some(Penetration { depth, normal: e * if c < 0.0 { -1.0 } else { 1.0 } });
                    }
                }
                best
            }
        }
    }

    /// The force on a tool point at `x` moving with `v`, and its linear part (see the module).
    pub fn contact(&self, x: &Vec3, v: &Vec3) -> ContactForce {
        let Some(p) = self.penetration(x) else { return ContactForce::none() };
        let n = p.normal;
        let v_n = v.dot(&n);
        let f_n = (self.stiffness * p.depth - self.damping * v_n).max(0.0);
        if f_n == 0.0 {
            return ContactForce::none();
        }
        let v_t = v - n * v_n;
        let slip = (v_t.norm_squared() + SLIP_SPEED * SLIP_SPEED).sqrt();
        let drag = self.friction * f_n / slip;
        let nn = n * n.transpose();
        ContactForce {
            force: n * f_n - v_t * drag,
            active: true,
            stiffness: nn * self.stiffness,
            damping: nn * self.damping + (Mat3::identity() - nn) * drag,
        }
    }
}

/// Up to [`MAX_OBJECTS`] objects.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Environment {
    objects: [Option<Object>; MAX_OBJECTS],
}

impl Environment {
    /// Nothing to touch.
    pub const EMPTY: Environment = Environment { objects: [None; MAX_OBJECTS] };

    /// The objects of `specs` (`env[1]` first), or why one is refused.
    pub fn from_specs(specs: &[ObjectSpec; MAX_OBJECTS]) -> Result<Environment, ModelError> {
        let mut env = Environment::EMPTY;
        for (k, s) in specs.iter().enumerate() {
            env.objects[k] = s.object(k + 1)?;
        }
        Ok(env)
    }

    /// No object at all.
    pub fn is_empty(&self) -> bool {
        self.objects.iter().all(Option::is_none)
    }

    /// The objects in force.
    pub fn objects(&self) -> impl Iterator<Item = &Object> {
        self.objects.iter().flatten()
    }

    /// The summed force of every object on a tool point at `x` moving with `v`, and its
    /// linear part.
    pub fn contact(&self, x: &Vec3, v: &Vec3) -> ContactForce {
        let mut total = ContactForce::none();
        for o in self.objects() {
            let c = o.contact(x, v);
            if c.active {
                total.force += c.force;
                total.stiffness += c.stiffness;
                total.damping += c.damping;
                total.active = true;
            }
        }
        total
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn object(shape: i32, size: [f64; 3]) -> Object {
        let spec = ObjectSpec {
            shape,
            center: [0.1, 0.2, 0.3],
            axis: [0.0, 0.0, 2.0],
            size,
            stiffness: 1e4,
            damping: 10.0,
            friction: 0.5,
        };
        spec.object(1).unwrap().unwrap()
    }

    #[test]
    fn a_point_pressed_into_a_plane_feels_k_delta() {
        let table = object(1, [0.0; 3]);
        let c = table.contact(&Vec3::new(0.0, 0.0, 0.298), &Vec3::zeros());
        assert!((c.force - Vec3::new(0.0, 0.0, 1e4 * 0.002)).norm() < 1e-9);
        assert!(table.contact(&Vec3::new(0.0, 0.0, 0.301), &Vec3::zeros()).force == Vec3::zeros());
        // Leaving faster than the spring returns it: no pull.
        assert!(!table.contact(&Vec3::new(0.0, 0.0, 0.299), &Vec3::new(0.0, 0.0, 2.0)).active);
    }

    #[test]
    fn sliding_friction_is_mu_times_the_normal_force_against_the_motion() {
        let table = object(1, [0.0; 3]);
        let c = table.contact(&Vec3::new(0.0, 0.0, 0.299), &Vec3::new(0.2, 0.0, 0.0));
        let f_n = 1e4 * 0.001;
        assert!((c.force.z - f_n).abs() < 1e-9);
        assert!((c.force.x + 0.5 * f_n).abs() < 1e-4 * f_n, "{}", c.force.x);
    }

    #[test]
    fn depth_and_normal_of_each_shape_are_the_nearest_faces() {
        let ball = object(3, [0.05, 0.0, 0.0]);
        let p = ball.penetration(&Vec3::new(0.13, 0.2, 0.3)).unwrap();
        assert!((p.depth - 0.02).abs() < 1e-12 && (p.normal - Vec3::x()).norm() < 1e-12);
        let rod = object(4, [0.02, 0.2, 0.0]);
        let p = rod.penetration(&Vec3::new(0.1, 0.215, 0.3)).unwrap();
        assert!((p.depth - 0.005).abs() < 1e-12 && (p.normal - Vec3::y()).norm() < 1e-12);
        let p = rod.penetration(&Vec3::new(0.1, 0.2, 0.395)).unwrap();
        assert!((p.depth - 0.005).abs() < 1e-12 && (p.normal - Vec3::z()).norm() < 1e-12);
        assert!(rod.penetration(&Vec3::new(0.1, 0.2, 0.41)).is_none());
        let block = object(2, [0.1, 0.2, 0.04]);
        let p = block.penetration(&Vec3::new(0.1, 0.2, 0.29)).unwrap();
        assert!((p.depth - 0.01).abs() < 1e-12 && (p.normal + Vec3::z()).norm() < 1e-12);
        assert!(block.penetration(&Vec3::new(0.1, 0.2, 0.33)).is_none());
    }

    #[test]
    fn the_linear_part_is_the_derivative_of_the_force() {
        let table = object(1, [0.0; 3]);
        let (x, v) = (Vec3::new(0.0, 0.0, 0.299), Vec3::new(0.03, -0.02, -0.01));
        let c = table.contact(&x, &v);
        for j in 0..3 {
            let e = Vec3::ith(j, 1e-7);
            let dx = (table.contact(&(x + e), &v).force - table.contact(&(x - e), &v).force) / 2e-7;
            let dv = (table.contact(&x, &(v + e)).force - table.contact(&x, &(v - e)).force) / 2e-7;
            // The normal spring and damper exactly; friction's slope along the slip is below its
            // secant (the secant is what the implicit step takes).
            assert!((dx.z + c.stiffness[(2, j)]).abs() < 1e-3 * 1e4, "K column {j}");
            assert!((dv.z + c.damping[(2, j)]).abs() < 1e-3, "D column {j}");
        }
    }

    #[test]
    fn bad_settings_are_refused_with_the_objects_name() {
        let mut s =
            ObjectSpec { shape: 3, axis: [0.0, 0.0, 1.0], size: [0.0; 3], stiffness: 1.0, ..Default::default() };
        let e = s.object(2).unwrap_err().to_string();
        assert!(e.contains("env[2]") && e.contains("size[1]"), "{e}");
        s.shape = 9;
        assert!(s.object(2).unwrap_err().to_string().contains("shape"));
        s = ObjectSpec { shape: 1, axis: [0.0; 3], ..Default::default() };
        assert!(s.object(1).unwrap_err().to_string().contains("axis"));
    }
}
