//! The tick allocates nothing: a counting global allocator sees no allocation over ticks that
//! cross every path (enable, motion, walls in contact, clutch, gain change, faults).

use teleop_core::guidance::WallSetSpec;
use teleop_core::mapping::PositionGain;
use teleop_core::{Controller, TickInputs};

#[global_allocator]
static GLOBAL: test_support::CountingAllocator = test_support::CountingAllocator;

#[test]
fn the_tick_never_allocates() {
    let mut ctl = Controller::from_defaults();
    let spec = WallSetSpec::from_json(include_str!("../data/walls/paper_cylinder.json")).unwrap();
    ctl.set_walls(spec.walls.as_slice()).unwrap();
    let qm = ctl.master().params.home;
    let qs = ctl.slave().home_joints().unwrap().q;
    let theta = ctl.slave().five_bar().actuators_from_joints(&qs);
    let mut inp = TickInputs { master_q: qm, slave_theta: theta, enable: true, ..Default::default() };
    let mut sink = 0.0;
    let before = test_support::allocations();
    for k in 0..3000 {
        let s = k as f64 * 1e-3;
        inp.master_q[0] = qm[0] + 0.06 * s.sin(); // out through the cylinder and back
        inp.master_qd[0] = 0.06 * s.cos();
        inp.clutch = (1000..1100).contains(&k);
        inp.enable = !(2000..2010).contains(&k);
        inp.slave_thetad[2] = if k == 2500 { f64::NAN } else { 0.0 };
        if k == 1500 {
            ctl.set_gains(PositionGain::scalar(2.0), 2.0).unwrap();
        }
        let out = ctl.step(&inp);
        sink += out.master_tau[0] + out.slave_tau[1];
    }
    let after = test_support::allocations();
    assert_eq!(after - before, 0, "allocations inside the tick loop");
    assert!(sink.is_finite());
    test_support::assert_counter_works();
}
