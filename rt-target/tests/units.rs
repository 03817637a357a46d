//! SI ↔ drive unit conversion: definitions written out here, and round trips.

use std::f64::consts::{PI, TAU};

use rt_target::bus::description::BusDescription;
use rt_target::canopen::units::Scaling;

#[test]
fn conversions_follow_the_definitions_and_round_trip() {
    let desc = BusDescription::from_json(rt_target::DEFAULT_BUS_JSON).unwrap();
    let node = |arm: &str, j: u8| {
        desc.buses
            .iter()
            .flat_map(|b| &b.nodes)
            .find(|n| format!("{:?}", n.arm).to_lowercase() == arm && n.joint == j)
            .unwrap()
            .clone()
    };
    // A revolute joint: one joint revolution is gear_ratio motor revolutions of counts_per_rev.
    let n = node("slave", 1);
    let s = Scaling::of(&n);
    assert_eq!(s.position_to_counts(TAU), (n.gear_ratio * f64::from(n.counts_per_rev)) as i32);
    assert_eq!(s.position_to_counts(-PI / 2.0), -(n.gear_ratio * f64::from(n.counts_per_rev) / 4.0) as i32);
    // Rated motor torque through the gear: 1000 per mille = rated_torque · gear_ratio at the joint.
    assert_eq!(s.torque_to_permille(n.rated_torque * n.gear_ratio), 1000);
    assert!((s.permille_to_torque(-500) + 0.5 * n.rated_torque * n.gear_ratio).abs() < 1e-12);
    // The prismatic joint 3 of the master: gear_ratio motor revolutions per metre.
    let p = node("master", 3);
    let sp = Scaling::of(&p);
    assert_eq!(sp.position_to_counts(1.0), (p.gear_ratio * f64::from(p.counts_per_rev)).round() as i32);
    // Force: power balance F v = tau_m w_m with w_m = 2 pi g v.
    let force_at_rated = p.rated_torque * TAU * p.gear_ratio;
    assert_eq!(sp.torque_to_permille(force_at_rated), 1000);
    for n in desc.buses.iter().flat_map(|b| &b.nodes) {
        let s = Scaling::of(n);
        let quantum = 1.0 / s.counts_per_unit;
        for k in -50..=50 {
            let q = n.limits.position_min + (n.limits.position_max - n.limits.position_min) * (k + 50) as f64 / 100.0;
            assert!((s.counts_to_position(s.position_to_counts(q)) - q).abs() <= 0.5 * quantum + 1e-12);
            let v = 0.3 * k as f64;
            assert!((s.counts_to_velocity(s.velocity_to_counts(v)) - v).abs() <= 0.5 * quantum + 1e-12);
            let t = n.limits.torque_max * k as f64 / 50.0;
            assert!((s.permille_to_torque(s.torque_to_permille(t)) - t).abs() <= 0.5 * s.torque_per_permille + 1e-12);
        }
        // Integers survive the trip back exactly.
        for c in [-100_000, -1, 0, 1, 123_456] {
            assert_eq!(s.position_to_counts(s.counts_to_position(c)), c);
        }
        // Out of range saturates instead of wrapping; NaN is no torque.
        assert_eq!(s.torque_to_permille(1e12), i16::MAX);
        assert_eq!(s.torque_to_permille(f64::NAN), 0);
        assert_eq!(s.position_to_counts(-1e30), i32::MIN);
    }
}
