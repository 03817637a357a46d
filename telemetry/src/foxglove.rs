//! Foxglove's own schemas beside the telemetry's, so Foxglove's 3D and plot panels open a
//! recording as it is: each arm's joint state as `foxglove.FrameTransforms` (the frames of
//! its URDF, `docs/urdf/`, prefixed by the arm: `master/link3`), and the stick's and the
//! tool's poses as `foxglove.PoseInFrame`. JSON encoding, with Foxglove's JSON Schemas.
//!
//! The arms share no frame: a `world` frame holds the master's base at its origin and the
//! slave's base at [`SLAVE_BASE_IN_WORLD`], for viewing only.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion};
use serde_json::{json, Value};
use teleop_core::kinematics::dh::DhChain;
use teleop_core::kinematics::{Chula3, FiveBar, MasterArm};
use teleop_core::params::defaults;
use teleop_core::{Pose, Rot3, Vec3};

use crate::Key;

/// Where a viewer draws the slave's base in `world`, m: beside the master.
pub const SLAVE_BASE_IN_WORLD: [f64; 3] = [0.0, -0.8, 0.0];

/// The name of `foxglove.FrameTransforms`.
pub const FRAME_TRANSFORMS: &str = "foxglove.FrameTransforms";
/// The name of `foxglove.PoseInFrame`.
pub const POSE_IN_FRAME: &str = "foxglove.PoseInFrame";

fn time_schema() -> Value {
    json!({ "type": "object", "title": "time", "properties": {
        "sec": { "type": "integer", "minimum": 0 },
        "nsec": { "type": "integer", "minimum": 0, "maximum": 999_999_999 } } })
}

fn xyz_schema(title: &str, w: bool) -> Value {
    let mut p = json!({ "x": { "type": "number" }, "y": { "type": "number" }, "z": { "type": "number" } });
    if w {
        p["w"] = json!({ "type": "number" });
    }
    json!({ "type": "object", "title": title, "properties": p })
}

/// Foxglove's JSON Schema of `name` ([`FRAME_TRANSFORMS`] or [`POSE_IN_FRAME`]).
pub fn schema(name: &str) -> Value {
    let transform = json!({ "type": "object", "title": "foxglove.FrameTransform", "properties": {
        "timestamp": time_schema(),
        "parent_frame_id": { "type": "string" },
        "child_frame_id": { "type": "string" },
        "translation": xyz_schema("foxglove.Vector3", false),
        "rotation": xyz_schema("foxglove.Quaternion", true) } });
    if name == FRAME_TRANSFORMS {
        json!({ "title": FRAME_TRANSFORMS, "type": "object",
                "properties": { "transforms": { "type": "array", "items": transform } } })
    } else {
        json!({ "title": POSE_IN_FRAME, "type": "object", "properties": {
            "timestamp": time_schema(),
            "frame_id": { "type": "string" },
            "pose": { "type": "object", "title": "foxglove.Pose", "properties": {
                "position": xyz_schema("foxglove.Vector3", false),
                "orientation": xyz_schema("foxglove.Quaternion", true) } } } })
    }
}

fn stamp(ns: u64) -> Value {
    json!({ "sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000 })
}

fn quaternion(r: &Rot3) -> Value {
    let q = UnitQuaternion::from_rotation_matrix(r);
    json!({ "x": q.i, "y": q.j, "z": q.k, "w": q.w })
}

fn transform(ns: u64, parent: &str, child: &str, p: &Pose) -> Value {
    json!({ "timestamp": stamp(ns), "parent_frame_id": parent, "child_frame_id": child,
            "translation": { "x": p.p.x, "y": p.p.y, "z": p.p.z }, "rotation": quaternion(&p.r) })
}

fn floats<const N: usize>(v: &Value) -> Option<[f64; N]> {
    let a = v.as_array().filter(|a| a.len() == N)?;
    let mut out = [0.0; N];
    for (o, x) in out.iter_mut().zip(a) {
        *o = x.as_f64()?;
    }
    Some(out)
}

/// One Foxglove message derived from a telemetry payload.
#[derive(Clone, Debug, PartialEq)]
pub struct Derived {
    /// Its topic.
    pub topic: String,
    /// [`FRAME_TRANSFORMS`] or [`POSE_IN_FRAME`].
    pub schema: &'static str,
    /// The message.
    pub message: Value,
}

/// The arms' geometry (nominal, as the URDF models), to turn joint states into frames.
pub struct Frames {
    master: DhChain<6>,
    slave: DhChain<6>,
    five_bar: FiveBar,
}

impl Default for Frames {
    fn default() -> Self {
        let slave = Chula3::new(defaults::chula3());
        Frames {
            master: *MasterArm::new(defaults::master_arm()).chain(),
            slave: *slave.chain(),
            five_bar: *slave.five_bar(),
        }
    }
}

impl Frames {
    /// The frames of `arm` (`"master"`, `"slave"`) at DH joints `q`, stamped `ns`.
    fn chain(&self, ns: u64, arm: &str, chain: &DhChain<6>, q: &[f64; 6], base: [f64; 3]) -> Value {
        let frame = |i: usize| if i == 0 { format!("{arm}/base_link") } else { format!("{arm}/link{i}") };
        let mut ts = vec![transform(ns, "world", &frame(0), &Pose { p: Vec3::from(base), r: Rot3::identity() })];
        for (i, link) in chain.links.iter().enumerate() {
            ts.push(transform(ns, &frame(i), &frame(i + 1), &link.transform(q[i])));
        }
        ts.push(transform(ns, &frame(6), &format!("{arm}/tool"), &chain.tool));
        json!({ "transforms": ts })
    }

    /// The Foxglove messages of payload `v` of key `k` of rig `rig` at `ns` (none for keys
    /// without, or a payload with a missing or null number).
    pub fn derive(&self, rig: &str, k: Key, v: &Value, ns: u64) -> Option<Derived> {
        let topic = |s: &str| format!("teleop/{rig}/{s}");
        let pose = |frame: &str| -> Option<Value> {
            let x: [f64; 3] = floats(&v["x"])?;
            let r: [f64; 9] = floats(&v["R"])?;
            let rot = Rotation3::from_matrix_unchecked(Matrix3::from_row_slice(&r));
            Some(json!({ "timestamp": stamp(ns), "frame_id": frame, "pose": {
                "position": { "x": x[0], "y": x[1], "z": x[2] }, "orientation": quaternion(&rot) } }))
        };
        let (t, schema, message) = match k {
            Key::MasterJointState => {
                ("master/tf", FRAME_TRANSFORMS, self.chain(ns, "master", &self.master, &floats(&v["q"])?, [0.0; 3]))
            }
            Key::SlaveJointState => {
                let q = self.five_bar.joints_from_actuators(&floats(&v["theta"])?);
                ("slave/tf", FRAME_TRANSFORMS, self.chain(ns, "slave", &self.slave, &q, SLAVE_BASE_IN_WORLD))
            }
            Key::MasterPose => ("master/pose_in_frame", POSE_IN_FRAME, pose("master/base_link")?),
            Key::SlavePose => ("slave/pose_in_frame", POSE_IN_FRAME, pose("slave/base_link")?),
            _ => return None,
        };
        Some(Derived { topic: topic(t), schema, message })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tool frame composed from the transforms is the forward kinematics of the chain.
    #[test]
    fn the_frames_compose_to_the_stick() {
        let f = Frames::default();
        let q = [0.1, 1.4, 0.4, 0.2, -0.3, 0.5];
        let d = f.derive("sim", Key::MasterJointState, &json!({ "q": q }), 1_500_000_000).unwrap();
        assert_eq!(d.topic, "teleop/sim/master/tf");
        let mut pose = Pose { p: Vec3::zeros(), r: Rot3::identity() };
        for t in d.message["transforms"].as_array().unwrap() {
            let tr = &t["translation"];
            let r = &t["rotation"];
            let p = Vec3::new(tr["x"].as_f64().unwrap(), tr["y"].as_f64().unwrap(), tr["z"].as_f64().unwrap());
            let quat = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                r["w"].as_f64().unwrap(),
                r["x"].as_f64().unwrap(),
                r["y"].as_f64().unwrap(),
                r["z"].as_f64().unwrap(),
            ));
            pose = Pose { p: pose.p + pose.r * p, r: pose.r * quat.to_rotation_matrix() };
        }
        let fk = f.master.forward(&q);
        assert!((pose.p - fk.p).norm() < 1e-12, "{} vs {}", pose.p, fk.p);
        assert_eq!(d.message["transforms"][0]["timestamp"], json!({ "sec": 1, "nsec": 500_000_000 }));
    }

    #[test]
    fn a_pose_carries_its_quaternion() {
        let f = Frames::default();
        let v = json!({ "x": [0.4, 0.0, 0.2], "R": [0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0] });
        let d = f.derive("sim", Key::MasterPose, &v, 0).unwrap();
        let o = &d.message["pose"]["orientation"];
        // 90° about z.
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert!((o["z"].as_f64().unwrap() - h).abs() < 1e-12 && (o["w"].as_f64().unwrap() - h).abs() < 1e-12);
        assert!(f.derive("sim", Key::MasterPose, &json!({ "x": [null, 0.0, 0.0], "R": [] }), 0).is_none());
    }
}
