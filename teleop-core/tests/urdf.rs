//! The URDF models in `docs/urdf/` (written by `cargo xtask docs`, which xtask's tests and
//! `docs --check` keep current) against the arms' own forward kinematics: the files are read
//! with a scan of their own, independent of the generator, and their chains composed from the
//! joints' `<origin>` and `<axis>` alone.

mod common;

use common::Rng;
use teleop_core::kinematics::{Chula3, MasterArm};
use teleop_core::math::{rot_x, rot_y, rot_z, so3_exp, Pose, Vec3};
use teleop_core::params::defaults;

/// Position (m) and rotation-matrix entries to which the URDF must give the arm's pose.
const TOLERANCE: f64 = 1e-9;
const CONFIGURATIONS: usize = 100;

/// One `<joint>` of a URDF file.
struct Joint {
    kind: String,
    parent: String,
    child: String,
    origin: Pose,
    axis: Vec3,
    /// `<limit lower upper>` of a moving joint.
    limits: Option<(f64, f64)>,
}

/// The value of `name="..."` in the first `<tag ...>` of `xml`.
fn attribute<'a>(xml: &'a str, tag: &str, name: &str) -> Option<&'a str> {
    let start = xml.find(&format!("<{tag} "))?;
    let element = &xml[start..start + xml[start..].find('>')?];
    let key = format!(" {name}=\"");
    let value = &element[element.find(&key)? + key.len()..];
    Some(&value[..value.find('"')?])
}

fn numbers(text: &str) -> Vec<f64> {
    text.split_whitespace().map(|x| x.parse().unwrap_or_else(|e| panic!("{x:?}: {e}"))).collect()
}

fn vec3(text: &str) -> Vec3 {
    let v = numbers(text);
    assert_eq!(v.len(), 3, "{text:?} is not three numbers");
    Vec3::new(v[0], v[1], v[2])
}

/// URDF's `<origin xyz rpy>`: `R = RotZ(yaw) RotY(pitch) RotX(roll)`, both optional (zero).
fn origin(joint: &str) -> Pose {
    let p = attribute(joint, "origin", "xyz").map_or(Vec3::zeros(), vec3);
    let rpy = attribute(joint, "origin", "rpy").map_or(Vec3::zeros(), vec3);
    Pose { p, r: rot_z(rpy.z) * rot_y(rpy.y) * rot_x(rpy.x) }
}

/// Every `<joint>` element of `xml`.
fn joints(xml: &str) -> Vec<Joint> {
    let required = |j: &str, tag: &str, name: &str| {
        attribute(j, tag, name).unwrap_or_else(|| panic!("a joint without <{tag} {name}>: {j}")).to_owned()
    };
    xml.split("<joint ")
        .skip(1)
        .map(|rest| {
            let j = &format!("<joint {}", &rest[..rest.find("</joint>").expect("every <joint> is closed")]);
            let limit = |name| attribute(j, "limit", name).map(|v| v.parse::<f64>().unwrap());
            Joint {
                kind: required(j, "joint", "type"),
                parent: required(j, "parent", "link"),
                child: required(j, "child", "link"),
                origin: origin(j),
                // URDF's default axis is x.
                axis: attribute(j, "axis", "xyz").map_or(Vec3::x(), vec3),
                limits: limit("lower").zip(limit("upper")),
            }
        })
        .collect()
}

/// The joints from `base_link` to the last link, in order; each link has one child (a serial
/// chain) and every joint is on the way.
fn serial_chain(xml: &str) -> Vec<Joint> {
    let mut rest = joints(xml);
    let mut chain = Vec::new();
    let mut link = "base_link".to_owned();
    while let Some(k) = rest.iter().position(|j| j.parent == link) {
        let j = rest.remove(k);
        assert!(rest.iter().all(|o| o.parent != link), "{link} has more than one child");
        link = j.child.clone();
        chain.push(j);
    }
    assert!(rest.is_empty(), "joints off the chain from base_link: {}", rest.len());
    chain
}

/// The last link's pose at joint values `q` (one per moving joint, in chain order).
fn forward(chain: &[Joint], q: &[f64]) -> Pose {
    let mut q = q.iter();
    let mut t = Pose::identity();
    for j in chain {
        t = t.compose(&j.origin);
        let motion = match j.kind.as_str() {
            "fixed" => continue,
            "revolute" => Pose { p: Vec3::zeros(), r: so3_exp(&(j.axis * *q.next().unwrap())) },
            "prismatic" => Pose { p: j.axis * *q.next().unwrap(), r: Pose::identity().r },
            other => panic!("joint type {other}"),
        };
        t = t.compose(&motion);
    }
    assert!(q.next().is_none(), "more joint values than moving joints");
    t
}

fn read(name: &str) -> String {
    let path = format!("{}/../docs/urdf/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e} (run `cargo xtask docs`)"))
}

/// The moving joints' limits are the data file's, and at random configurations within them
/// the chain's last link is where `pose` puts the tool.
fn check(name: &str, min: &[f64; 6], max: &[f64; 6], pose: impl Fn(&[f64; 6]) -> Pose) {
    let chain = serial_chain(&read(name));
    assert_eq!(chain.last().unwrap().child, "tool", "{name}: the chain ends at the tool frame");
    let limits: Vec<_> = chain.iter().filter_map(|j| j.limits).collect();
    let expected: Vec<_> = (0..6).map(|i| (min[i], max[i])).collect();
    assert_eq!(limits, expected, "{name}: joint limits");
    let mut rng = Rng::new(0x5552_4446);
    for _ in 0..CONFIGURATIONS {
        let q = rng.within(min, max);
        let (urdf, kinematics) = (forward(&chain, &q), pose(&q));
        let dp = (urdf.p - kinematics.p).amax();
        let dr = (urdf.r.matrix() - kinematics.r.matrix()).amax();
        assert!(dp <= TOLERANCE && dr <= TOLERANCE, "{name} at q = {q:?}: position off by {dp}, rotation by {dr}");
    }
}

#[test]
fn the_master_arm_urdf_is_its_forward_kinematics() {
    let arm = MasterArm::new(defaults::master_arm());
    check("master_arm.urdf", &arm.params.joint_min, &arm.params.joint_max, |q| arm.forward(q));
}

/// In DH joints `q`: the five-bar between the actuators and joints 2–3 is not in the URDF.
#[test]
fn the_chula3_urdf_is_its_dh_chain() {
    let arm = Chula3::new(defaults::chula3());
    check("chula3.urdf", &arm.params.joint_min, &arm.params.joint_max, |q| arm.chain().frames(q).tool);
}

#[test]
fn the_scan_reads_defaults_and_attributes() {
    let xml = r#"<robot><joint name="a" type="fixed"><parent link="base_link"/><child link="tool"/></joint></robot>"#;
    let chain = serial_chain(xml);
    assert_eq!((chain.len(), chain[0].kind.as_str(), chain[0].axis), (1, "fixed", Vec3::x()));
    assert_eq!(chain[0].origin, Pose::identity());
    let xml = r#"<joint type="revolute"><parent link="base_link"/><child link="l"/><origin rpy="0 0 1.5" xyz="1 2 3"/>
                 <axis xyz="0 0 1"/><limit effort="1" lower="-1" upper="2" velocity="1"/></joint>"#;
    let j = &serial_chain(xml)[0];
    assert_eq!((j.origin.p, j.limits), (Vec3::new(1.0, 2.0, 3.0), Some((-1.0, 2.0))));
    assert!((j.origin.r.matrix() - rot_z(1.5).matrix()).amax() < 1e-15);
}
