//! Prints the master and slave home poses and a few mapped poses (mm, deg at this edge).
use teleop_core::kinematics::{Chula3, MasterArm};
use teleop_core::mapping::{Mapping, OrientationMode, PositionGain};
use teleop_core::math::{EulerZyz, Pose};
use teleop_core::params::defaults;

fn mm(p: &teleop_core::Vec3) -> String {
    format!("[{:8.3} {:8.3} {:8.3}] mm", p.x * 1e3, p.y * 1e3, p.z * 1e3)
}

fn deg(x: f64) -> f64 {
    x.to_degrees()
}

fn main() {
    let master = MasterArm::new(defaults::master_arm());
    let slave = Chula3::new(defaults::chula3());
    let qm = master.params.home;
    let pm = master.forward(&qm);
    println!(
        "master home q = [{:.1}°, {:.1}°, {:.1} mm, {:.1}°, {:.1}°, {:.1}°]",
        deg(qm[0]),
        deg(qm[1]),
        qm[2] * 1e3,
        deg(qm[3]),
        deg(qm[4]),
        deg(qm[5])
    );
    println!("master stick at {}", mm(&pm.p));
    let home = slave.home_joints().expect("home pose is reachable");
    let qs = home.q;
    println!("slave home q  = [{}]", qs.iter().map(|v| format!("{:.2}°", deg(*v))).collect::<Vec<_>>().join(", "));
    let ps = slave.forward(&qs);
    println!("slave tool at {}", mm(&ps.p));
    println!(
        "slave actuators = [{}]",
        slave
            .five_bar()
            .actuators_from_joints(&qs)
            .iter()
            .map(|v| format!("{:.2}°", deg(*v)))
            .collect::<Vec<_>>()
            .join(", ")
    );
    for gp in [0.5, 1.0, 2.0, 3.0] {
        let mut map = Mapping::new(PositionGain::scalar(gp), gp, OrientationMode::So3);
        map.anchor(&pm, &ps);
        let mut q = qm;
        q[0] += 0.05;
        q[2] += 0.02;
        q[4] += 0.1;
        let moved: Pose = master.forward(&q);
        let m = map.map(&moved);
        let (e, _) = EulerZyz::from_rotation(&m.pose.r, 0.0);
        let ik = slave.inverse(&m.pose, &qs);
        println!(
            "Gp = {gp:3.1}: master {} -> slave {}  zyz [{:.1} {:.1} {:.1}]°  IK {}",
            mm(&moved.p),
            mm(&m.pose.p),
            deg(e.alpha),
            deg(e.beta),
            deg(e.gamma),
            if ik.is_ok() { "ok" } else { "fails" }
        );
    }
}
