//! The controller's tick-to-tick state as a typed [`Snapshot`], and the [`StateVisitor`] that
//! walks its named values: one list of fields serves saving, restoring and checking (an FMU
//! encodes the values with its layer's codec; this crate stays free of any format).

use super::{Controller, Mode, ParamError};
use crate::codes::Coded;
use crate::control::{PidMemory, Stiction};
use crate::force::{ContactEstimate, PassivityController};
use crate::guidance::{Approach, ProxyState, WallEnergy};
use crate::mapping::Mapping;
use crate::math::Vec3;

/// The largest sensor reading or bias a restored snapshot may hold, N or N·m.
const MAX_SENSOR_READING: f64 = 1e4;

/// Visits the named values of a [`Snapshot`] ([`Snapshot::visit`]). A saver reads each value;
/// a loader overwrites it (and leaves it as it was when it refuses what it read, keeping the
/// first error for itself).
pub trait StateVisitor {
    /// Real values (SI units); every one of a real snapshot is finite.
    fn reals(&mut self, name: &'static str, values: &mut [f64]);
    /// A flag.
    fn flag(&mut self, name: &'static str, value: &mut bool);
    /// A coded value, saved as its code (one of its table's).
    fn choice<T: Coded>(&mut self, name: &'static str, value: &mut T);
}

/// Everything in a [`Controller`] that changes from tick to tick: what an FMU state must carry
/// besides the parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Snapshot {
    /// The teleoperation mode.
    pub mode: Mode,
    /// The mapping re-anchors at the next enabled tick.
    pub reanchor: bool,
    /// The slave's target joint angles, rad.
    pub q_des: [f64; 6],
    /// The memory of each slave actuator's PID.
    pub pids: [PidMemory; 6],
    /// Gains, mode and anchors of the mapping.
    pub mapping: Mapping,
    /// The wall proxy.
    pub proxy: ProxyState,
    /// The slave target's approach to the proxy.
    pub approach: Approach,
    /// Whether `q_des` is a target the PIDs hold.
    pub holding: bool,
    /// The reference actuator rates of the last tick, rad/s.
    pub thetad_des: [f64; 6],
    /// The master's static-friction holds.
    pub stiction: Stiction,
    /// The walls' energy account (the force held since the last tick included).
    pub wall_energy: WallEnergy,
    /// The wrist sensor's bias and the contact estimate's filters.
    pub contact: ContactEstimate,
    /// The force-feedback channel's energy account.
    pub passivity: PassivityController,
}

impl Snapshot {
    /// The layout of [`Snapshot::visit`]'s values: bumped whenever a field is added, removed
    /// or changes size, so a saved snapshot of another layout is refused (a test pins it).
    pub const LAYOUT: u16 = 6;

    /// Walks every value, in a fixed order.
    pub fn visit(&mut self, v: &mut impl StateVisitor) {
        v.choice("mode", &mut self.mode);
        v.flag("reanchor", &mut self.reanchor);
        v.reals("q_des", &mut self.q_des);
        let mut integral = self.pids.map(|p| p.integral);
        let mut rate = self.pids.map(|p| p.rate_filtered);
        v.reals("pid.integral", &mut integral);
        v.reals("pid.rate", &mut rate);
        self.pids = core::array::from_fn(|i| PidMemory { integral: integral[i], rate_filtered: rate[i] });
        self.mapping.visit(v);
        v.reals("proxy.position", self.proxy.position.as_mut_slice());
        v.flag("proxy.valid", &mut self.proxy.valid);
        v.reals("approach.target", self.approach.target.as_mut_slice());
        v.reals("approach.image", self.approach.image.as_mut_slice());
        v.flag("holding", &mut self.holding);
        v.reals("thetad_des", &mut self.thetad_des);
        v.reals("stiction.anchor", &mut self.stiction.anchor);
        v.flag("stiction.engaged", &mut self.stiction.engaged);
        v.reals("wall.energy", core::slice::from_mut(&mut self.wall_energy.energy));
        v.reals("wall.energy.force", self.wall_energy.force.as_mut_slice());
        v.reals("wall.energy.stick", self.wall_energy.stick.as_mut_slice());
        v.reals("ft.bias", &mut self.contact.bias);
        v.reals("ft.force", self.contact.force.as_mut_slice());
        v.reals("ft.accel", self.contact.accel.as_mut_slice());
        let mut started = self.contact.velocity.is_some();
        let mut velocity = self.contact.velocity.unwrap_or_else(Vec3::zeros);
        v.flag("ft.started", &mut started);
        v.reals("ft.velocity", velocity.as_mut_slice());
        self.contact.velocity = started.then_some(velocity);
        let mut bias = [f64::from(self.contact.bias_left), f64::from(self.contact.bias_count)];
        v.reals("ft.bias_window", &mut bias);
        // Counts (checked by `restore`); a stray fraction is cut.
        (self.contact.bias_left, self.contact.bias_count) = (bias[0] as u32, bias[1] as u32);
        let mut energy = self.passivity.energy();
        v.reals("passivity.energy", core::slice::from_mut(&mut energy));
        self.passivity.set_energy(energy);
    }

    /// Whether every Real value is finite.
    pub fn all_finite(&self) -> bool {
        struct Finite(bool);
        impl StateVisitor for Finite {
            fn reals(&mut self, _: &'static str, values: &mut [f64]) {
                self.0 &= values.iter().all(|x| x.is_finite());
            }
            fn flag(&mut self, _: &'static str, _: &mut bool) {}
            fn choice<T: Coded>(&mut self, _: &'static str, _: &mut T) {}
        }
        let mut check = Finite(true);
        let mut copy = *self;
        copy.visit(&mut check);
        check.0
    }
}

impl Controller {
    /// The tick-to-tick state, for saving.
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            mode: self.mode,
            reanchor: self.reanchor,
            q_des: self.q_des,
            pids: self.pids.map(|p| p.memory()),
            mapping: self.mapping,
            proxy: self.walls.proxy_state(),
            approach: self.approach,
            holding: self.holding,
            thetad_des: self.thetad_des,
            stiction: self.stiction,
            wall_energy: self.wall_energy,
            contact: self.contact,
            passivity: self.passivity,
        }
    }

    /// Restores a [`Controller::snapshot`] (of a controller with the same arms and settings);
    /// refuses numbers that cannot be one, changing nothing: a value that is not finite, a
    /// target beyond the slave's plausible envelope, PID memories beyond their limits or the
    /// plausible rates, a mapping with other gains, anchors out of reach, a wall proxy
    /// (or approach point) farther than the mapping can reach, a held wall force or stick point the walls and the
    /// master cannot give.
    pub fn restore(&mut self, snap: &Snapshot) -> Result<(), ParamError> {
        let bad = |why| Err(ParamError::Invalid(why));
        if !snap.all_finite() {
            return bad("controller snapshot: a value is not finite");
        }
        if !self.slave.plausible(&snap.q_des, &[0.0; 6]) {
            return bad("controller snapshot: the slave target is outside the slave's plausible joint range");
        }
        let rates = snap.pids.map(|p| p.rate_filtered);
        let integrals_ok = (0..6).all(|i| snap.pids[i].integral.abs() <= self.pids[i].gains.integral_limit);
        if !integrals_ok
            || !self.slave.params.plausible.rates_within(&rates)
            || !self.slave.params.plausible.rates_within(&snap.thetad_des)
        {
            return bad(
                "controller snapshot: a PID memory is beyond its integral limit, or a rate beyond the plausible rates",
            );
        }
        if !self.master.plausible(&snap.stiction.anchor, &[0.0; 6]) {
            return bad("controller snapshot: a master stiction anchor is outside the master's plausible joint range");
        }
        let (master_reach, slave_reach) = (self.master.reach(), self.slave.reach());
        if !snap.mapping.consistent_with(&self.mapping, master_reach, slave_reach) {
            return bad("controller snapshot: the mapping is not one of these gains and arms");
        }
        // The proxy follows the mapped stick: within the slave's reach plus the gain times
        // the master's whole workspace.
        let image_reach = slave_reach + 2.0 * snap.mapping.gp().0.norm() * master_reach;
        let points = [snap.proxy.position, snap.approach.target, snap.approach.image];
        if points.iter().any(|p| p.norm() > image_reach) {
            return bad("controller snapshot: the wall proxy or the slave target's approach is out of reach");
        }
        if snap.wall_energy.stick.norm() > master_reach {
            return bad("controller snapshot: the wall energy's stick point is beyond the master's reach");
        }
        // A sensor reads at most some kN; its bias and the estimate are bounded by that.
        let sensor_bound = |v: &[f64]| v.iter().all(|x| x.abs() <= MAX_SENSOR_READING);
        if !sensor_bound(&snap.contact.bias) || !sensor_bound(snap.contact.force.as_slice()) {
            return bad("controller snapshot: the sensor's bias or the contact estimate is beyond any sensor's range");
        }
        // The bias window is a few hundred readings at any period the settings allow.
        let window = crate::math::real::ceil(super::feedback::BIAS_WINDOW / self.params.ts) + 1.0;
        if f64::from(snap.contact.bias_left) + f64::from(snap.contact.bias_count) > window {
            return bad("controller snapshot: the sensor's bias window is longer than the settings' period allows");
        }
        if snap.wall_energy.force.norm() > self.wall_force_bound(&snap.mapping) {
            return bad("controller snapshot: the held wall force is beyond what the walls can give");
        }
        self.mode = snap.mode;
        self.reanchor = snap.reanchor;
        self.q_des = snap.q_des;
        for (pid, memory) in self.pids.iter_mut().zip(snap.pids) {
            pid.set_memory(memory);
        }
        self.mapping = snap.mapping;
        self.walls.set_proxy_state(snap.proxy);
        self.approach = snap.approach;
        self.holding = snap.holding;
        self.thetad_des = snap.thetad_des;
        self.stiction = snap.stiction;
        self.wall_energy = snap.wall_energy;
        self.contact = snap.contact;
        self.passivity = snap.passivity;
        Ok(())
    }

    /// A bound of the wall force on a stick within the master's reach, N (loose: for checks
    /// of restored states): every wall's `K1` times the largest master-side depth the map
    /// allows (the slave's reach plus the mapped master workspace, back through `G_p^-1`) plus
    /// its `K2` times the fastest stick (every joint at its plausible rate, a lever of the
    /// reach, or 1 for the slider).
    fn wall_force_bound(&self, mapping: &Mapping) -> f64 {
        let (master_reach, slave_reach) = (self.master.reach(), self.slave.reach());
        let gp = mapping.gp().0;
        let gp_inv = gp.try_inverse().map_or(f64::INFINITY, |m| m.norm());
        let depth = gp_inv * (slave_reach + 2.0 * gp.norm() * master_reach) + 2.0 * master_reach;
        let speed = (1.0 + master_reach) * self.master.params.plausible.max_rate.iter().sum::<f64>();
        let (k1, k2) = self.walls.iter().fold((0.0, 0.0), |(a, b), w| (a + w.gains.k1, b + w.gains.k2));
        k1 * depth + k2 * speed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Records each visited value's name and size.
    struct Layout(Vec<(&'static str, usize)>);

    impl StateVisitor for Layout {
        fn reals(&mut self, name: &'static str, values: &mut [f64]) {
            self.0.push((name, values.len()));
        }
        fn flag(&mut self, name: &'static str, _: &mut bool) {
            self.0.push((name, 1));
        }
        fn choice<T: Coded>(&mut self, name: &'static str, _: &mut T) {
            self.0.push((name, 1));
        }
    }

    /// Changing what a snapshot holds must bump [`Snapshot::LAYOUT`]: update both together.
    #[test]
    fn the_layout_is_pinned_to_its_version() {
        let mut snap = Controller::from_defaults().snapshot();
        let mut layout = Layout(Vec::new());
        snap.visit(&mut layout);
        let want = [
            ("mode", 1),
            ("reanchor", 1),
            ("q_des", 6),
            ("pid.integral", 6),
            ("pid.rate", 6),
            ("mapping.gp", 9),
            ("mapping.gr", 1),
            ("mapping.mode", 1),
            ("mapping.master_ref.p", 3),
            ("mapping.master_ref.r", 9),
            ("mapping.slave_ref.p", 3),
            ("mapping.slave_ref.r", 9),
            ("mapping.euler_mr", 3),
            ("mapping.euler_sr", 3),
            ("mapping.last_alpha_m", 1),
            ("proxy.position", 3),
            ("proxy.valid", 1),
            ("approach.target", 3),
            ("approach.image", 3),
            ("holding", 1),
            ("thetad_des", 6),
            ("stiction.anchor", 6),
            ("stiction.engaged", 1),
            ("wall.energy", 1),
            ("wall.energy.force", 3),
            ("wall.energy.stick", 3),
            ("ft.bias", 6),
            ("ft.force", 3),
            ("ft.accel", 3),
            ("ft.started", 1),
            ("ft.velocity", 3),
            ("ft.bias_window", 2),
            ("passivity.energy", 1),
        ];
        assert_eq!((Snapshot::LAYOUT, layout.0.as_slice()), (6, &want[..]));
    }

    #[test]
    fn a_visit_that_changes_nothing_gives_the_snapshot_back() {
        struct Keep;
        impl StateVisitor for Keep {
            fn reals(&mut self, _: &'static str, _: &mut [f64]) {}
            fn flag(&mut self, _: &'static str, _: &mut bool) {}
            fn choice<T: Coded>(&mut self, _: &'static str, _: &mut T) {}
        }
        let snap = Controller::from_defaults().snapshot();
        let mut copy = snap;
        copy.visit(&mut Keep);
        assert_eq!(copy, snap);
        assert!(snap.all_finite());
    }
}
