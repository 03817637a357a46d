//! Arm plants and the adapter that puts one joint of a plant behind each emulated drive.

use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::sync::Arc;

use crate::bus::description::SimAxis;
use crate::emulator::{Axis, Setpoint};

/// A model of one whole arm: six joints stepped together (a coupled rigid-body model steps
/// them as one). Torques and states are at the drives' axes, in SI (rad or m, N·m or N).
pub trait ArmPlant: Send {
    /// Integrates over `dt` with the drives' torques held. A step the model refuses (a
    /// non-finite result) keeps the state and is counted in [`ArmPlant::failed_steps`].
    fn step(&mut self, drive_torque: &[f64; 6], dt: f64);
    /// Axis positions.
    fn q(&self) -> [f64; 6];
    /// Axis velocities.
    fn qd(&self) -> [f64; 6];
    /// Puts the arm at `q`, `qd` (the link uses it to hold braked axes).
    fn set_state(&mut self, q: &[f64; 6], qd: &[f64; 6]);
    /// Steps the model refused so far.
    fn failed_steps(&self) -> u64;
    /// The wrench the tool side applies to a wrist force/torque sensor (sensor frame, `[F; M]`,
    /// N and N·m) under the drives' torques `drive_torque` held, or with the arm held at rest
    /// when `at_rest` (a brake engaged); `None` for an arm without one.
    fn wrist_wrench(&self, _drive_torque: &[f64; 6], _at_rest: bool) -> Option<[f64; 6]> {
        None
    }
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
    fn set_state(&mut self, q: &[f64; 6], qd: &[f64; 6]) {
        (**self).set_state(q, qd)
    }
    fn failed_steps(&self) -> u64 {
        (**self).failed_steps()
    }
    fn wrist_wrench(&self, drive_torque: &[f64; 6], at_rest: bool) -> Option<[f64; 6]> {
        (**self).wrist_wrench(drive_torque, at_rest)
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
    braked: AtomicBool,
}

fn load(a: &AtomicU64) -> f64 {
    f64::from_bits(a.load(Ordering::Relaxed))
}

fn store(a: &AtomicU64, v: f64) {
    a.store(v.to_bits(), Ordering::Relaxed)
}

/// One joint of an [`ArmPlant`] as an emulator [`Axis`]: the drive's torque (or its brake) goes
/// to the plant, the plant's state comes back; `advance` only notes that the drive's SYNC
/// happened (the plant is stepped by its [`ArmLink`] once all six drives have acted).
pub struct PlantAxis {
    cells: Arc<[JointCell; 6]>,
    joint: usize,
    torque: f64,
    braked: bool,
    position_gain: f64,
    velocity_gain: f64,
}

impl Axis for PlantAxis {
    fn apply_torque(&mut self, torque: f64) {
        (self.torque, self.braked) = (torque, false);
    }
    fn apply_position_target(&mut self, setpoint: Setpoint, torque_limit: f64) {
        // The drive's own position loop (CSP), on the plant's state at the step start.
        let c = &self.cells[self.joint];
        let t = self.position_gain * (setpoint.position - load(&c.q))
            + self.velocity_gain * (setpoint.velocity - load(&c.qd))
            + setpoint.torque;
        (self.torque, self.braked) = (t.clamp(-torque_limit, torque_limit), false);
    }
    fn apply_brake(&mut self) {
        (self.torque, self.braked) = (0.0, true);
    }
    fn moves_without_sync(&self) -> bool {
        false
    }
    fn advance(&mut self, _dt: f64) {
        // The plant steps by its link's period: the SYNC period of the description.
        let c = &self.cells[self.joint];
        store(&c.torque, self.torque);
        c.braked.store(self.braked, Ordering::Relaxed);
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
    /// Where each braked axis was when its brake engaged (the brake holds it there).
    locked: [Option<f64>; 6],
    /// The drives' torques of the last step.
    tau: [f64; 6],
}

impl<P: ArmPlant> ArmLink<P> {
    /// `plant`, stepped by `dt` (the SYNC period) per cycle.
    pub fn new(plant: P, dt: f64) -> ArmLink<P> {
        let cells: Arc<[JointCell; 6]> = Arc::new(Default::default());
        let link = ArmLink { plant, cells, dt, steps: 0, locked: [None; 6], tau: [0.0; 6] };
        link.publish();
        link
    }

    /// The axis for joint `joint` (1..=6), with the drive's CSP loop gains from `sim`.
    pub fn axis(&self, joint: u8, sim: &SimAxis) -> PlantAxis {
        PlantAxis {
            cells: Arc::clone(&self.cells),
            joint: usize::from(joint - 1),
            torque: 0.0,
            // Until its drive first acts, an axis is as its drive left it at power-up.
            braked: false,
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
        self.tau = tau;
        let q_now = self.plant.q();
        for (j, c) in self.cells.iter().enumerate() {
            let braked = c.braked.load(Ordering::Relaxed);
            self.locked[j] = braked.then(|| self.locked[j].unwrap_or(q_now[j]));
        }
        if self.locked.iter().all(Option::is_some) {
            // Every axis braked: nothing moves (and the model need not be integrated).
            self.plant.set_state(&self.locked.map(|l| l.unwrap_or_default()), &[0.0; 6]);
        } else {
            self.plant.step(&tau, self.dt);
            if self.locked.iter().any(Option::is_some) {
                // A brake is a rigid lock: the braked axes are put back where they engaged,
                // at rest; the free ones keep what the step gave them.
                let (mut q, mut qd) = (self.plant.q(), self.plant.qd());
                for j in 0..6 {
                    if let Some(l) = self.locked[j] {
                        (q[j], qd[j]) = (l, 0.0);
                    }
                }
                self.plant.set_state(&q, &qd);
            }
        }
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

    /// The wrench on the arm's wrist sensor after the last step ([`ArmPlant::wrist_wrench`]):
    /// with a brake engaged the arm is taken at rest.
    pub fn wrist_wrench(&self) -> Option<[f64; 6]> {
        self.plant.wrist_wrench(&self.tau, self.locked.iter().any(Option::is_some))
    }

    /// Plant steps taken (SYNCs served, braked or not).
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Axes whose brake is engaged (bit `j` for axis `j + 1`).
    pub fn braked(&self) -> u8 {
        (0..6).filter(|&j| self.locked[j].is_some()).fold(0, |b, j| b | (1 << j))
    }
}
