//! Arm plants and the adapter that puts one joint of a plant behind each emulated drive.

use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};
use std::sync::Arc;

use crate::bus::description::SimAxis;
use crate::emulator::{Axis, InertiaAxis};

/// A model of one whole arm: six joints stepped together (a coupled rigid-body model steps
/// them as one). Torques and states are at the joints, in SI (rad or m, N·m or N).
pub trait ArmPlant: Send {
    /// Integrates over `dt` with the drives' torques held.
    fn step(&mut self, drive_torque: &[f64; 6], dt: f64);
    /// Joint positions.
    fn q(&self) -> [f64; 6];
    /// Joint velocities.
    fn qd(&self) -> [f64; 6];
}

impl<P: ArmPlant + ?Sized> ArmPlant for Box<P> {
    fn step(&mut self, drive_torque: &[f64; 6], dt: f64) {
        (**self).step(drive_torque, dt)
    }
    fn q(&self) -> [f64; 6] {
        (**self).q()
    }
    fn qd(&self) -> [f64; 6] {
        (**self).qd()
    }
}

/// Six independent joints, each an inertia with viscous friction (the description's `sim`
/// values), integrated exactly per step.
#[derive(Clone, Copy, Debug)]
pub struct DecoupledArm {
    params: [SimAxis; 6],
    q: [f64; 6],
    qd: [f64; 6],
}

impl DecoupledArm {
    /// At rest at `q0`.
    pub fn new(params: [SimAxis; 6], q0: [f64; 6]) -> DecoupledArm {
        DecoupledArm { params, q: q0, qd: [0.0; 6] }
    }
}

impl ArmPlant for DecoupledArm {
    fn step(&mut self, tau: &[f64; 6], dt: f64) {
        for j in 0..6 {
            (self.q[j], self.qd[j]) = InertiaAxis::step_exact(&self.params[j], self.q[j], self.qd[j], tau[j], dt);
        }
    }
    fn q(&self) -> [f64; 6] {
        self.q
    }
    fn qd(&self) -> [f64; 6] {
        self.qd
    }
}

/// What one joint's drive and the plant exchange, as `f64` bits in atomics so that drives on
/// several buses (and threads) share one plant without locks.
#[derive(Default)]
struct JointCell {
    torque: AtomicU64,
    q: AtomicU64,
    qd: AtomicU64,
    advanced: AtomicU32,
}

fn load(a: &AtomicU64) -> f64 {
    f64::from_bits(a.load(Ordering::Relaxed))
}

fn store(a: &AtomicU64, v: f64) {
    a.store(v.to_bits(), Ordering::Relaxed)
}

/// One joint of an [`ArmPlant`] as an emulator [`Axis`]: the drive's torque goes to the plant,
/// the plant's state comes back; `advance` only notes that the drive's SYNC happened (the plant
/// is stepped by its [`ArmLink`] once all six drives have applied their torques).
pub struct PlantAxis {
    cells: Arc<[JointCell; 6]>,
    joint: usize,
    torque: f64,
    position_gain: f64,
    velocity_gain: f64,
}

impl Axis for PlantAxis {
    fn apply_torque(&mut self, torque: f64) {
        self.torque = torque;
    }
    fn apply_position_target(&mut self, position: f64, torque_limit: f64) {
        // The drive's own position loop (CSP), on the plant's state at the step start.
        let c = &self.cells[self.joint];
        let t = self.position_gain * (position - load(&c.q)) - self.velocity_gain * load(&c.qd);
        self.torque = t.clamp(-torque_limit, torque_limit);
    }
    fn advance(&mut self, _dt: f64) {
        // The plant steps by its link's period: the SYNC period of the description.
        let c = &self.cells[self.joint];
        store(&c.torque, self.torque);
        c.advanced.fetch_add(1, Ordering::Relaxed);
    }
    fn position(&self) -> f64 {
        load(&self.cells[self.joint].q)
    }
    fn velocity(&self) -> f64 {
        load(&self.cells[self.joint].qd)
    }
    fn torque_actual(&self) -> f64 {
        self.torque
    }
}

/// One arm's plant and the cells its six [`PlantAxis`] share.
pub struct ArmLink<P> {
    plant: P,
    cells: Arc<[JointCell; 6]>,
    dt: f64,
    steps: u64,
}

impl<P: ArmPlant> ArmLink<P> {
    /// `plant`, stepped by `dt` (the SYNC period) per cycle.
    pub fn new(plant: P, dt: f64) -> ArmLink<P> {
        let cells: Arc<[JointCell; 6]> = Arc::new(Default::default());
        let link = ArmLink { plant, cells, dt, steps: 0 };
        link.publish();
        link
    }

    /// The axis for joint `joint` (1..=6), with the drive's CSP loop gains from `sim`.
    pub fn axis(&self, joint: u8, sim: &SimAxis) -> PlantAxis {
        PlantAxis {
            cells: Arc::clone(&self.cells),
            joint: usize::from(joint - 1),
            torque: 0.0,
            position_gain: sim.position_gain,
            velocity_gain: sim.velocity_gain,
        }
    }

    fn publish(&self) {
        let (q, qd) = (self.plant.q(), self.plant.qd());
        for j in 0..6 {
            store(&self.cells[j].q, q[j]);
            store(&self.cells[j].qd, qd[j]);
        }
    }

    /// Steps the plant once every drive has applied its torque for this SYNC (or one drive has
    /// done so twice, when another has stopped answering SYNCs); true when it stepped.
    pub fn service(&mut self) -> bool {
        let counts = self.cells.each_ref().map(|c| c.advanced.load(Ordering::Relaxed));
        let (lo, hi) = (counts.iter().min().copied().unwrap_or(0), counts.iter().max().copied().unwrap_or(0));
        if lo == 0 && hi < 2 {
            return false;
        }
        let tau = self.cells.each_ref().map(|c| load(&c.torque));
        self.plant.step(&tau, self.dt);
        for c in self.cells.iter() {
            c.advanced.store(0, Ordering::Relaxed);
        }
        self.publish();
        self.steps += 1;
        true
    }

    /// The plant.
    pub fn plant(&self) -> &P {
        &self.plant
    }

    /// Plant steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }
}
