//! What the tick reads and writes: [`TickInputs`], [`TickOutputs`] with its codes ([`Mode`],
//! [`Status`]), and [`OUTPUTS`], the one table of the outputs every consumer names — the
//! controller FMU declares its output variables from it, telemetry publishes it, the interface
//! documentation lists it.
//!
//! Adding an output is one field of [`TickOutputs`] and one row of [`OUTPUTS`] (and the tick
//! line that sets it).
//!
//! # Example
//!
//! ```
//! use teleop_core::tick::{Field, TickOutputs, OUTPUTS};
//!
//! let mut out = TickOutputs::default();
//! out.x_sd = [0.357, 0.0, 0.182];
//! let row = OUTPUTS.iter().find(|o| o.name == "x_sd").unwrap();
//! let Field::Reals(get) = row.field else { unreachable!() };
//! assert_eq!(get(&mut out), &[0.357, 0.0, 0.182]);
//! assert_eq!(row.len(), 3);
//! ```

use core::fmt;

use crate::codes::{CodeList, FlagList};
use crate::kinematics::master::JOINT_EFFORT_UNITS;
use crate::kinematics::Singularities;
use crate::math::{rot_from_row_major, EulerZyz};

crate::coded! {
    /// Teleoperation mode.
    #[derive(Default)]
    pub enum Mode {
        #[default]
        Disabled = 0, "disabled", "no torque on either arm";
        Enabled = 1, "enabled", "the slave follows the master";
        Clutched = 2, "clutched", "the slave holds; the master moves freely";
    }
}

crate::flags! {
    /// Bits of [`TickOutputs::status`]; empty means all is well.
    pub struct Status: u32 {
        NON_FINITE_INPUT = 1, "non_finite_input", "non-finite input (torques zero)";
        UNREACHABLE = 2, "unreachable", "target unreachable (held)";
        JOINT_LIMIT = 4, "joint_limit", "beyond joint limits (held)";
        NEAR_SINGULARITY = 8, "near_singularity", "near a singularity";
        WALL_NOT_PASSIVE = 16, "wall_not_passive", "walls not passive at this pose (stick damping <= K1 Ts/2 + K2 + free-space damping)";
        MASTER_SATURATED = 32, "master_saturated", "master torque saturated";
        SLAVE_SATURATED = 64, "slave_saturated", "slave torque saturated";
        EULER_DEGENERATE = 128, "euler_degenerate", "Z-Y-Z mapping degenerate";
        IMPLAUSIBLE_INPUT = 256, "implausible_input",
            "implausible measurement (outside the arms' joint range plus margin, or faster than their largest rate: torques zero)";
    }
}

/// What the controller reads each tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TickInputs {
    /// Master joint positions (rad; joint 3 m).
    pub master_q: [f64; 6],
    /// Master joint rates.
    pub master_qd: [f64; 6],
    /// Slave actuator angles, rad.
    pub slave_theta: [f64; 6],
    /// Slave actuator rates, rad/s.
    pub slave_thetad: [f64; 6],
    /// Teleoperation enabled (deadman).
    pub enable: bool,
    /// Clutch pressed.
    pub clutch: bool,
    /// The slave's wrist sensor, `[Fx, Fy, Fz, Mx, My, Mz]` in its frame (the tool frame's
    /// axes), N and N·m: what the tool side applies to it (zeros without a sensor).
    pub slave_ft: [f64; 6],
}

/// Z-Y-Z angles `[alpha, beta, gamma]` of the three orientations, rad: derived from the
/// rotation matrices by [`TickOutputs::with_euler`], not by the tick (which needs them only in
/// the paper's orientation mode).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EulerOutputs {
    /// Of the master stick, `R_m`.
    pub m: [f64; 3],
    /// Of the desired slave orientation, `R_sd`.
    pub sd: [f64; 3],
    /// Of the measured slave orientation, `R_s`.
    pub s: [f64; 3],
}

const IDENTITY: [f64; 9] = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];

/// What the controller writes each tick (every output of the FMU contract, and more); the
/// default is the idle tick's: zeros, identity orientations, disabled.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TickOutputs {
    /// Master joint torques, N·m (joint 3: N).
    pub master_tau: [f64; 6],
    /// Slave actuator torques, N·m.
    pub slave_tau: [f64; 6],
    /// Desired slave actuator angles, rad.
    pub slave_theta_des: [f64; 6],
    /// Desired slave DH joint angles, rad.
    pub slave_q_des: [f64; 6],
    /// Desired slave tool position `X_sd`, m.
    pub x_sd: [f64; 3],
    /// Desired slave tool orientation `R_sd`, row-major.
    pub r_sd: [f64; 9],
    /// Master stick position `X_m`, m.
    pub x_m: [f64; 3],
    /// Master stick orientation `R_m`, row-major.
    pub r_m: [f64; 9],
    /// Slave tool position from its encoders, m.
    pub x_s: [f64; 3],
    /// Slave tool orientation from its encoders, row-major.
    pub r_s: [f64; 9],
    /// Z-Y-Z angles of the orientations (zero until [`with_euler`](Self::with_euler)).
    pub euler: EulerOutputs,
    /// `|X_sd - X_s|`, m.
    pub err_pos: f64,
    /// Angle between `R_sd` and `R_s`, rad.
    pub err_rot: f64,
    /// Wall force on the master stick (master base frame), N.
    pub wall_f: [f64; 3],
    /// The stick is beyond a wall.
    pub wall_contact: bool,
    /// Deepest penetration of a wall, in the slave's workspace, m.
    pub wall_penetration: f64,
    /// Energy the walls have given the stick since the walls were set or the mapping
    /// anchored, J (> 0: the walls were active; [`crate::guidance::observer`]).
    pub wall_energy: f64,
    /// The master stick's image in the slave's workspace, `X_sr + G_p (X_m - X_mr)`, m (the
    /// target before the walls; `X_sd` when not enabled).
    pub x_mapped: [f64; 3],
    /// The walls' proxy, the allowed point the slave is held to, slave base frame, m (the
    /// image without proxy walls; `X_sd` when not enabled).
    pub wall_proxy: [f64; 3],
    /// The environment's force on the slave's tool estimated from the wrist sensor, slave base
    /// frame, N (zero with force feedback off).
    pub force_estimate: [f64; 3],
    /// The force reflected to the stick, master base frame, N (with the passivity
    /// controller's damping; in the master's force with the walls').
    pub force_reflected: [f64; 3],
    /// The force-feedback channel's observed energy, J (>= 0: passive; mode 2 keeps it so).
    pub passivity_energy: f64,
    /// Teleoperation mode.
    pub mode: Mode,
    /// Singularities the slave target is near.
    pub near: Singularities,
    /// Status bits, empty = ok.
    pub status: Status,
}

impl Default for TickOutputs {
    fn default() -> Self {
        TickOutputs {
            master_tau: [0.0; 6],
            slave_tau: [0.0; 6],
            slave_theta_des: [0.0; 6],
            slave_q_des: [0.0; 6],
            x_sd: [0.0; 3],
            r_sd: IDENTITY,
            x_m: [0.0; 3],
            r_m: IDENTITY,
            x_s: [0.0; 3],
            r_s: IDENTITY,
            euler: EulerOutputs::default(),
            err_pos: 0.0,
            err_rot: 0.0,
            wall_f: [0.0; 3],
            wall_contact: false,
            wall_penetration: 0.0,
            wall_energy: 0.0,
            x_mapped: [0.0; 3],
            wall_proxy: [0.0; 3],
            force_estimate: [0.0; 3],
            force_reflected: [0.0; 3],
            passivity_energy: 0.0,
            mode: Mode::Disabled,
            near: Singularities::default(),
            status: Status::empty(),
        }
    }
}

fn zyz(r: &[f64; 9]) -> [f64; 3] {
    EulerZyz::from_rotation(&rot_from_row_major(r), 0.0).0.to_array()
}

impl TickOutputs {
    /// Z-Y-Z angles `[alpha, beta, gamma]` of the master stick, rad (computed on demand: the
    /// tick itself needs them only in the paper's orientation mode).
    pub fn euler_m(&self) -> [f64; 3] {
        zyz(&self.r_m)
    }

    /// Z-Y-Z angles of the desired slave orientation, rad.
    pub fn euler_sd(&self) -> [f64; 3] {
        zyz(&self.r_sd)
    }

    /// Z-Y-Z angles of the measured slave orientation, rad.
    pub fn euler_s(&self) -> [f64; 3] {
        zyz(&self.r_s)
    }

    /// These outputs with [`euler`](Self::euler) filled in (for readers, after the ticks).
    pub fn with_euler(mut self) -> Self {
        self.euler = EulerOutputs { m: self.euler_m(), sd: self.euler_sd(), s: self.euler_s() };
        self
    }
}

/// Where one output lives in [`TickOutputs`], by type.
#[derive(Clone, Copy)]
pub enum Field {
    /// Real numbers (a scalar is a slice of one).
    Reals(for<'a> fn(&'a mut TickOutputs) -> &'a mut [f64]),
    /// A Boolean.
    Boolean(for<'a> fn(&'a mut TickOutputs) -> &'a mut bool),
    /// The mode, as its code.
    Mode(for<'a> fn(&'a mut TickOutputs) -> &'a mut Mode),
    /// The status bits, as an integer.
    Status(for<'a> fn(&'a mut TickOutputs) -> &'a mut Status),
}

/// Units of an output.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Units {
    /// A pure number or a code.
    None,
    /// One unit and display unit (`""`: none) for every element.
    All(&'static str, &'static str),
    /// Per element: `(unit, display unit or "")`.
    Each(&'static [(&'static str, &'static str)]),
}

/// One output as every consumer names it.
#[derive(Clone, Copy)]
pub struct Output {
    /// The FMU variable's name (an array: `name[1..n]`); also its telemetry name.
    pub name: &'static str,
    /// Where it lives.
    pub field: Field,
    /// Its units.
    pub units: Units,
    /// What it is (the codes or bits of coded outputs follow, see [`Output::description`]).
    pub text: &'static str,
}

impl Output {
    const fn new(name: &'static str, field: Field, text: &'static str) -> Self {
        Output { name, field, units: Units::None, text }
    }

    const fn reals(
        name: &'static str,
        f: for<'a> fn(&'a mut TickOutputs) -> &'a mut [f64],
        text: &'static str,
    ) -> Self {
        Output::new(name, Field::Reals(f), text)
    }

    const fn unit(self, unit: &'static str, display: &'static str) -> Self {
        Output { units: Units::All(unit, display), ..self }
    }

    const fn units(self, each: &'static [(&'static str, &'static str)]) -> Self {
        Output { units: Units::Each(each), ..self }
    }

    /// Elements: 1 for a scalar.
    pub fn len(&self) -> usize {
        match self.field {
            Field::Reals(get) => get(&mut TickOutputs::default()).len(),
            _ => 1,
        }
    }

    /// Whether it has no element (never: every output has at least one).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The description a person reads: the text, then the codes of a coded output.
    pub fn description(&self) -> Description<'_> {
        Description(self)
    }
}

/// [`Output::description`].
pub struct Description<'a>(&'a Output);

impl fmt::Display for Description<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let o = self.0;
        match o.field {
            Field::Mode(_) => write!(f, "{}: {}", o.text, CodeList::<Mode>::new()),
            Field::Status(_) => write!(f, "{}; bits: {}", o.text, FlagList(Status::TABLE)),
            _ => f.write_str(o.text),
        }
    }
}

/// Every output of the contract, in the order of the FMU's value references (add at the end
/// of a group only where the FMU's order allows; never rename).
pub const OUTPUTS: &[Output] = &[
    Output::reals("master.tau", |o| &mut o.master_tau, "master joint torques (N.m; joint 3: N)")
        .units(&JOINT_EFFORT_UNITS),
    Output::reals("slave.tau", |o| &mut o.slave_tau, "slave actuator torques").unit("N.m", ""),
    Output::reals("slave.theta_des", |o| &mut o.slave_theta_des, "desired slave actuator angles").unit("rad", "deg"),
    Output::reals("slave.q_des", |o| &mut o.slave_q_des, "desired slave DH joint angles").unit("rad", "deg"),
    Output::reals("x_sd", |o| &mut o.x_sd, "desired slave tool position X_sd, slave base frame").unit("m", "mm"),
    Output::reals("x_m", |o| &mut o.x_m, "master stick position X_m, master base frame").unit("m", "mm"),
    Output::reals("x_s", |o| &mut o.x_s, "slave tool position from its encoders").unit("m", "mm"),
    Output::reals("R_sd", |o| &mut o.r_sd, "desired slave tool orientation, row-major"),
    Output::reals("R_m", |o| &mut o.r_m, "master stick orientation, row-major"),
    Output::reals("R_s", |o| &mut o.r_s, "slave tool orientation from its encoders, row-major"),
    Output::reals("euler_m", |o| &mut o.euler.m, "Z-Y-Z angles (alpha, beta, gamma) of R_m").unit("rad", "deg"),
    Output::reals("euler_sd", |o| &mut o.euler.sd, "Z-Y-Z angles of R_sd").unit("rad", "deg"),
    Output::reals("euler_s", |o| &mut o.euler.s, "Z-Y-Z angles of R_s").unit("rad", "deg"),
    Output::reals("err.pos", |o| core::slice::from_mut(&mut o.err_pos), "|X_sd - X_s|").unit("m", "mm"),
    Output::reals("err.rot", |o| core::slice::from_mut(&mut o.err_rot), "angle between R_sd and R_s")
        .unit("rad", "deg"),
    Output::reals("wall.F", |o| &mut o.wall_f, "wall force on the stick, master base frame").unit("N", ""),
    Output::new("wall.contact", Field::Boolean(|o| &mut o.wall_contact), "the stick is beyond a wall"),
    Output::reals(
        "wall.penetration",
        |o| core::slice::from_mut(&mut o.wall_penetration),
        "deepest wall penetration, slave workspace",
    )
    .unit("m", "mm"),
    Output::reals(
        "wall.energy",
        |o| core::slice::from_mut(&mut o.wall_energy),
        "energy the walls gave the stick since they were set or the mapping anchored (> 0: active)",
    )
    .unit("J", "mJ"),
    Output::new("mode", Field::Mode(|o| &mut o.mode), "teleoperation mode"),
    Output::new("status", Field::Status(|o| &mut o.status), "0 ok"),
    Output::reals("x_mapped", |o| &mut o.x_mapped, "the stick's image X_sr + G_p (X_m - X_mr), before the walls")
        .unit("m", "mm"),
    Output::reals("wall.proxy", |o| &mut o.wall_proxy, "the walls' proxy: the allowed point nearest the stick's image")
        .unit("m", "mm"),
    Output::reals(
        "force.reflected",
        |o| &mut o.force_reflected,
        "force reflected to the stick from the slave's contact (force_feedback 1, 2), master base frame",
    )
    .unit("N", ""),
    Output::reals(
        "passivity.energy",
        |o| core::slice::from_mut(&mut o.passivity_energy),
        "energy of the force-feedback channel's passivity observer (>= 0: passive; force_feedback 2 keeps it so)",
    )
    .unit("J", "mJ"),
    Output::reals(
        "force.estimate",
        |o| &mut o.force_estimate,
        "the environment's force on the slave's tool from its wrist sensor (bias, payload weight and inertia removed, low-passed), slave base frame",
    )
    .unit("N", ""),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_every_field_is_distinct() {
        for (i, a) in OUTPUTS.iter().enumerate() {
            assert!(OUTPUTS[i + 1..].iter().all(|b| b.name != a.name), "{} twice", a.name);
        }
        // Each row points at its own storage: write a marker through one row, no other sees it.
        for (i, row) in OUTPUTS.iter().enumerate() {
            let mut o = TickOutputs::default();
            match row.field {
                Field::Reals(get) => get(&mut o).fill(1234.5),
                Field::Boolean(get) => *get(&mut o) = true,
                Field::Mode(get) => *get(&mut o) = Mode::Clutched,
                Field::Status(get) => *get(&mut o) = Status::all(),
            }
            for (j, other) in OUTPUTS.iter().enumerate().filter(|(j, _)| *j != i) {
                let mut p = o;
                let touched = match other.field {
                    Field::Reals(get) => get(&mut p).contains(&1234.5),
                    Field::Boolean(get) => *get(&mut p),
                    Field::Mode(get) => *get(&mut p) == Mode::Clutched,
                    Field::Status(get) => *get(&mut p) == Status::all(),
                };
                assert!(!touched, "rows {} and {j} ({}) share storage", row.name, other.name);
            }
        }
    }

    #[test]
    fn per_element_units_match_the_length() {
        for o in OUTPUTS {
            if let Units::Each(u) = o.units {
                assert_eq!(u.len(), o.len(), "{}", o.name);
            }
        }
    }

    #[test]
    fn mode_and_status_codes() {
        assert_eq!(<Mode as crate::codes::Coded>::TABLE.len(), 3);
        assert_eq!(i32::from(Status::WALL_NOT_PASSIVE | Status::UNREACHABLE), 18);
        assert_eq!(Status::try_from(512), Err(crate::codes::UnknownCode { type_name: "Status", code: 512 }));
        assert_eq!(Status::try_from(-1).map(|_| ()), Err(crate::codes::UnknownCode { type_name: "Status", code: -1 }));
        // The bits are the powers of two 1..=256, each once.
        let bits: u32 = Status::TABLE.iter().map(|f| f.value.bits()).sum();
        assert_eq!(bits, 511);
        assert_eq!(Mode::from_code(<Mode as crate::codes::Coded>::max_code()), Some(Mode::Clutched));
    }
}
