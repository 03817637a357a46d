//! The `controller` telemetry key carries every output of the core's table under the name the
//! FMU gives it, with the value the tick wrote.

use rt_target::telemetry::json::{controller_outputs, sample_payloads};
use rt_target::telemetry::{Sample, SAMPLE_KEYS};
use teleop_core::tick::OUTPUTS;
use teleop_core::{Controller, Status, TickInputs};

fn a_tick() -> teleop_core::TickOutputs {
    let mut ctl = Controller::from_defaults();
    let q = ctl.master().params.home;
    let mut qm = q;
    qm[4] += 0.6; // off the home's wrist singularity
    let theta = ctl.slave().five_bar().actuators_from_joints(&ctl.slave().home_joints().unwrap().q);
    let inp = TickInputs { master_q: qm, slave_theta: theta, enable: true, ..Default::default() };
    ctl.step(&inp);
    let mut moved = inp;
    moved.master_q[0] += 0.01;
    ctl.step(&moved)
}

#[test]
fn every_output_is_published_by_its_contract_name_with_the_ticks_value() {
    let mut out = a_tick();
    out.status |= Status::NEAR_SINGULARITY;
    let v = controller_outputs(&out);
    let m = v.as_object().unwrap();
    assert_eq!(m.len(), OUTPUTS.len(), "one entry per output");
    for o in OUTPUTS {
        assert!(m.contains_key(o.name), "{} missing", o.name);
    }
    let num = |k: &str, i: usize| m[k][i].as_f64().unwrap();
    for i in 0..3 {
        assert_eq!(num("x_sd", i), out.x_sd[i]);
        assert_eq!(num("x_m", i), out.x_m[i]);
        assert_eq!(num("euler_sd", i), out.euler_sd()[i], "derived outputs are filled in");
    }
    for i in 0..6 {
        assert_eq!(num("master.tau", i), out.master_tau[i]);
        assert_eq!(num("slave.q_des", i), out.slave_q_des[i]);
    }
    assert_eq!(m["err.pos"].as_f64().unwrap(), out.err_pos, "a scalar is a number");
    assert_eq!(m["wall.contact"], serde_json::json!(out.wall_contact));
    assert_eq!(m["mode"], "enabled");
    assert_eq!(m["status"].as_u64().unwrap(), u64::from(out.status.bits()));
    assert!(out.x_sd.iter().any(|x| *x != 0.0), "a real tick, not the idle outputs");
}

#[test]
fn the_controller_key_is_one_of_the_sample_payloads() {
    let s = Sample { out: a_tick(), cycle: 7, ..Sample::default() };
    let k = SAMPLE_KEYS.iter().position(|k| *k == "controller").expect("a controller key");
    let mut seq = [0u64; SAMPLE_KEYS.len()];
    seq[k] = 41;
    let p = &sample_payloads(&s, &seq)[k];
    assert_eq!(p["seq"], 41);
    assert_eq!(p["cycle"], 7);
    assert_eq!(p["x_s"][2].as_f64().unwrap(), s.out.x_s[2]);
}
