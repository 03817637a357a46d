//! The wrist force/torque sensor on the bus, master and emulator: it boots with the drives,
//! its scale is read from its dictionary, what the master decodes is what the emulator sent,
//! and at rest it reads the payload's weight rotated into the sensor frame.

mod common;

use rt_target::bus::description::BusDescription;
use rt_target::bus::inproc::{InprocBus, InprocEndpoint};
use rt_target::canopen::{BootProgress, CanopenMaster, Feedback};
use rt_target::rig::{model_plants, ArmPlant, VirtualRig};
use rt_target::teleop::TeleopConfig;

const FT_BUS_JSON: &str = include_str!("../data/bus-ft.json");

fn ft_desc() -> BusDescription {
    BusDescription::from_json(FT_BUS_JSON).unwrap()
}

#[test]
fn the_shipped_description_puts_the_sensor_on_a_bus_of_its_own_within_the_load_limit() {
    let d = ft_desc();
    let (bus, s) = d.ft_sensor().expect("a sensor");
    assert_eq!((bus, s.node_id, s.timeout_cycles), (4, 20, 3));
    assert!(d.buses[bus].nodes.is_empty());
    let loads = rt_target::bus::load::check_load(&d).expect("within the limit");
    assert_eq!(loads[bus].tpdo_frames, 2, "{}", loads[bus]);
    assert!((loads[bus].load - 0.306).abs() < 0.001, "{}", loads[bus]);
    // On a slave bus with its three drives it would not fit.
    let mut crowded = d.clone();
    crowded.buses[2].ft_sensor = crowded.buses[4].ft_sensor.take();
    crowded.buses.pop();
    let e = rt_target::bus::load::check_load(&crowded).unwrap_err();
    assert!(e.to_string().contains("[OVER] bus `slave-a`"), "{e}");
}

#[test]
fn descriptions_with_two_sensors_or_a_shared_node_id_are_refused() {
    let two = FT_BUS_JSON.replacen("\"bitrate\": 1000000,", "\"bitrate\": 1000000, \"ft_sensor\": {\"node_id\": 30, \"timeout_cycles\": 3, \"heartbeat_ms\": 50, \"heartbeat_timeout_ms\": 125},", 1);
    let e = BusDescription::from_json(&two).unwrap_err();
    assert!(e.0.contains("more than one ft_sensor"), "{e}");
    let shared = FT_BUS_JSON.replacen("\"bitrate\": 1000000,", "\"bitrate\": 1000000, \"ft_sensor\": {\"node_id\": 1, \"timeout_cycles\": 3, \"heartbeat_ms\": 50, \"heartbeat_timeout_ms\": 125},", 1);
    let e = BusDescription::from_json(&shared).unwrap_err();
    assert!(e.0.contains("node id 1 used twice"), "{e}");
    let zero = FT_BUS_JSON.replace("\"timeout_cycles\": 3", "\"timeout_cycles\": 0");
    assert!(BusDescription::from_json(&zero).unwrap_err().0.contains("timeout_cycles"));
}

#[test]
fn the_decoded_wrench_is_what_the_emulator_sent_within_a_count() {
    let mut rig = common::SimRig::new(ft_desc());
    rig.boot().expect("boot with the sensor");
    let (bus, _) = rig.desc.ft_sensor().unwrap();
    let load = [12.3, -4.56, 78.9, 0.123, -1.234, 2.5];
    rig.buses[bus].rack.ft_sensor_mut().unwrap().set_load(load);
    for _ in 0..20 {
        rig.cycle(|_, _, _| {});
    }
    let b = &mut rig.buses[bus];
    let cpu = b.rack.ft_sensor().unwrap().counts_per_unit();
    assert_eq!(cpu, [16, 752], "the plant model's resolution");
    for _ in 0..50 {
        b.master.read(&mut b.master_ep, rig.now_us, &mut b.feedback);
        let w = b.feedback.wrench.expect("the sensor's bus");
        assert!(w.fresh, "a complete reading every cycle");
        assert!(b.feedback.axes().is_empty(), "no drive on the sensor's bus");
        let r = w.reading.expect("scale read at boot");
        let (counts, status) = b.rack.ft_sensor().unwrap().sent();
        let bias = b.rack.ft_sensor().unwrap().data().bias;
        for i in 0..6 {
            let per = f64::from(cpu[i / 3]);
            assert!(
                (r.wrench[i] * per - f64::from(counts[i])).abs() < 1e-9,
                "axis {i}: {} vs {}",
                r.wrench[i],
                counts[i]
            );
            // Noise of about half a count on top of the count's rounding.
            assert!((r.wrench[i] - load[i] - bias[i]).abs() * per < 4.0, "axis {i}: {} for {}", r.wrench[i], load[i]);
        }
        assert!(!r.saturated && status == [0, 0]);
        b.master.write(&mut b.master_ep, &b.commands).unwrap();
        b.rack.poll(&mut b.rack_ep, rig.now_us);
        rig.now_us += rig.cycle_us;
    }
}

#[test]
fn a_load_beyond_the_range_is_sent_clipped_with_the_saturation_bit() {
    let mut rig = common::SimRig::new(ft_desc());
    rig.boot().unwrap();
    let (bus, _) = rig.desc.ft_sensor().unwrap();
    rig.buses[bus].rack.ft_sensor_mut().unwrap().set_external([0.0, 0.0, -200.0, 0.0, 0.0, 0.0]);
    for _ in 0..20 {
        rig.cycle(|_, _, _| {});
    }
    let b = &mut rig.buses[bus];
    b.master.read(&mut b.master_ep, rig.now_us, &mut b.feedback);
    let r = b.feedback.wrench.unwrap().reading.unwrap();
    assert!(r.saturated);
    assert_eq!(r.wrench[2], -145.0, "clipped at the range");
    assert_eq!(b.rack.ft_sensor().unwrap().sent().1, [1, 0], "forces saturated, moments not");
}

#[test]
fn a_scale_in_the_description_that_the_sensor_does_not_hold_fails_the_boot() {
    let json = FT_BUS_JSON.replace("\"node_id\": 20,", "\"node_id\": 20, \"counts_per_newton\": 1000,");
    let mut rig = common::SimRig::new(BusDescription::from_json(&json).unwrap());
    let e = rig.boot().unwrap_err();
    assert!(e.to_string().contains("node 20: counts per N (2100) is 0x10"), "{e}");
}

/// The virtual rig's masters and emulated devices on in-process buses, stepped in this thread.
struct Rig {
    rig: VirtualRig<InprocEndpoint>,
    masters: Vec<(CanopenMaster, InprocEndpoint, Feedback)>,
    now_us: u64,
    cycle_us: u64,
}

impl Rig {
    /// The default plants, the slave at actuator angles `theta`.
    fn new(theta: [f64; 6]) -> Rig {
        let desc = ft_desc();
        let (master, mut slave) = model_plants(&TeleopConfig::defaults().virtual_rig).unwrap();
        slave.set_state(&theta, &[0.0; 6]);
        let buses: Vec<InprocBus> = desc.buses.iter().map(|_| InprocBus::new(1024)).collect();
        let rig =
            VirtualRig::new(&desc, buses.iter().map(InprocBus::endpoint).collect(), Box::new(master), Box::new(slave))
                .unwrap();
        let masters = (0..desc.buses.len())
            .map(|i| (CanopenMaster::new(&desc, i).unwrap(), buses[i].endpoint(), Feedback::default()))
            .collect();
        Rig { rig, masters, now_us: 0, cycle_us: desc.cycle_us() }
    }

    fn boot(&mut self) {
        let mut ready = vec![false; self.masters.len()];
        while !ready.iter().all(|&r| r) {
            self.rig.poll(self.now_us);
            self.now_us += self.cycle_us;
            for (i, (m, ep, _)) in self.masters.iter_mut().enumerate() {
                if !ready[i] {
                    ready[i] = m.poll_boot(ep, self.now_us).expect("boot") == BootProgress::Ready;
                }
            }
            assert!(self.now_us < 3_000_000, "booted within 3 s");
        }
    }

    fn cycle(&mut self) {
        self.rig.poll(self.now_us);
        self.now_us += self.cycle_us;
        for (m, ep, fb) in &mut self.masters {
            m.read(ep, self.now_us, fb);
            m.write(ep, &Default::default()).unwrap();
        }
    }
}

#[test]
fn at_rest_the_sensor_reads_the_payloads_weight_in_its_frame() {
    let home = plant_fmus::models::Chula3Plant::from_defaults(2.0).unwrap().home_actuators();
    // Offsets from home: the tool tilted and turned so that gravity loads every force axis.
    let offsets = [[0.0; 6], [0.3, -0.2, 0.1, 0.8, -0.6, 0.4], [-0.5, 0.2, -0.3, -1.2, 0.9, -1.0]];
    for d in offsets {
        let theta: [f64; 6] = core::array::from_fn(|i| home[i] + d[i]);
        let mut r = Rig::new(theta);
        r.boot();
        // Drives off: the brakes hold the slave where it is.
        for (m, _, _) in &mut r.masters {
            m.disable();
        }
        for _ in 0..100 {
            r.cycle();
        }
        let mut p =
            plant_fmus::models::Chula3Plant::from_defaults(plant_fmus::models::defaults::chula3().payload).unwrap();
        let q = r.rig.slave().plant().q();
        p.set_state(plant_fmus::dynamics::JointState { q, qd: [0.0; 6] });
        let (rot, g, m) = (p.outputs().r, p.chain().dynamics().gravity, p.payload());
        let weight = [g.x * m, g.y * m, g.z * m];
        let expect: [f64; 3] = core::array::from_fn(|i| (0..3).map(|j| rot[3 * j + i] * weight[j]).sum());
        let sensor = r.rig.ft_sensor().unwrap();
        let bias = sensor.data().bias;
        let (bus, _) = ft_desc().ft_sensor().unwrap();
        let reading = r.masters[bus].2.wrench.unwrap().reading.unwrap();
        for i in 0..3 {
            let f = reading.wrench[i] - bias[i];
            assert!(
                (f - expect[i]).abs() < 0.25,
                "pose {theta:?} axis {i}: read {f:.3} N, m g in the sensor frame {:.3} N",
                expect[i]
            );
        }
        let norm = (0..3).map(|i| (reading.wrench[i] - bias[i]).powi(2)).sum::<f64>().sqrt();
        assert!((norm - m * 9.81).abs() < 0.25, "{norm} N for {m} kg");
    }
}
