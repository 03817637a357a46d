//! The checks of a network command, before anything reaches the loop. They are the FMU's own:
//! a parameter's range is the one its FMU variable declares (teleop-core's table of
//! `controller.json`, [`teleop_core::params::range_of`]), and the change is tried on a copy of
//! the controller in force, which refuses what the FMU's layer refuses (its `check`: a trial on
//! a clone). Beyond the FMU, fixtures are refused when the slave cannot reach them or when they
//! are not passive at the master's home pose. A refusal changes nothing.

use serde_json::{json, Value};
use teleop_core::controller::ControllerParams;
use teleop_core::guidance::WallSetSpec;
use teleop_core::mapping::PositionGain;
use teleop_core::params::range_of;
use teleop_core::Controller;

use super::verbs::MAX_PAYLOAD_BYTES;
use crate::teleop::Command;

/// A parameter the network may set.
pub struct Tunable {
    /// Its name: the FMU variable's.
    pub name: &'static str,
    /// The `controller.json` field whose range it takes (as the FMU variable does).
    pub field: &'static str,
    /// What it is.
    pub describe: &'static str,
    /// Its value in `ctl`.
    pub read: fn(&Controller) -> f64,
    /// The loop's command that sets it.
    pub command: fn(f64) -> Command,
}

fn gp(ctl: &Controller) -> f64 {
    ctl.mapping().gp().0[(0, 0)]
}

/// Every parameter the network may set.
pub const TUNABLES: [Tunable; 1] = [Tunable {
    name: "Gp",
    field: "gp",
    describe: "position gain G_p (and G_r when it follows G_p); a change re-anchors: no jump of the slave",
    read: gp,
    command: Command::Gain,
}];

/// A command that passed every check: what to send the loop, and the audit's old and new value.
#[derive(Clone, Debug, PartialEq)]
pub struct Checked {
    /// For the loop.
    pub command: Command,
    /// What it changes (a parameter's name, `fixtures`).
    pub what: String,
    /// Its value before.
    pub old: Value,
    /// Its value after.
    pub new: Value,
}

/// The controller in force as the network thread knows it: every accepted change is applied to
/// it too, so the next check starts from what the loop has.
#[derive(Clone, Debug)]
pub struct Shadow {
    ctl: Controller,
    /// The wall-set names in force, for the audit (`none`, `--walls` at start, the last file).
    fixtures: Value,
}

impl Shadow {
    /// A copy of the controller the loop starts with.
    pub fn new(ctl: &Controller) -> Shadow {
        Shadow { ctl: ctl.clone(), fixtures: json!({ "count": ctl.walls().len() }) }
    }

    /// The controller in force.
    pub fn controller(&self) -> &Controller {
        &self.ctl
    }

    /// Checks `set` with payload `payload`: `{"name": NAME, "value": NUMBER}`.
    pub fn set(&self, payload: &[u8]) -> Result<Checked, String> {
        let v = json_object(payload)?;
        let name = v.get("name").and_then(Value::as_str).ok_or("`name` (a string) is missing")?;
        let t = TUNABLES.iter().find(|t| t.name == name).ok_or_else(|| {
            let names: Vec<&str> = TUNABLES.iter().map(|t| t.name).collect();
            format!("`{name}` is not a parameter the network may set ({})", names.join(", "))
        })?;
        let value = v.get("value").and_then(Value::as_f64).ok_or("`value` (a number) is missing")?;
        if let Some(extra) = v.as_object().and_then(|m| m.keys().find(|k| *k != "name" && *k != "value")) {
            return Err(format!("unknown field `{extra}` (name, value)"));
        }
        range_of::<ControllerParams>(t.field).check(t.name, value)?;
        let command = (t.command)(value);
        self.trial(command)?;
        Ok(Checked { command, what: t.name.into(), old: json!((t.read)(&self.ctl)), new: json!(value) })
    }

    /// Checks `fixtures` with payload `payload`: a wall-set file's JSON.
    pub fn fixtures(&self, payload: &[u8]) -> Result<Checked, String> {
        let text = utf8(payload)?;
        let spec = WallSetSpec::from_json(text).map_err(|e| format!("not a wall-set file: {e}"))?;
        spec.build().map_err(|e| format!("fixtures: {e}"))?;
        let reach = self.ctl.slave().reach();
        for (i, w) in spec.walls.as_slice().iter().enumerate() {
            let c = w.center;
            let d = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
            if d > reach {
                return Err(format!(
                    "fixture {i}: its centre {c:?} is {d:.3} m from the slave's base, beyond its reach ({reach:.3} m)"
                ));
            }
        }
        let command = Command::Walls(spec.walls);
        self.trial(command)?;
        let b = design_damping();
        let p = spec.build().map_err(|e| format!("fixtures: {e}"))?.passivity(self.ctl.params().ts, b);
        if !p.passive() {
            return Err(format!(
                "fixtures not passive: they need {:.3} N.s/m of damping at the stick (K1 Ts/2 + |K2|), the master's design damping is {b:.3}",
                p.required
            ));
        }
        let new = json!({ "count": spec.walls.len() });
        Ok(Checked { command, what: "fixtures".into(), old: self.fixtures.clone(), new })
    }

    /// The controller with `command` applied, or the controller's refusal.
    fn trial(&self, command: Command) -> Result<Controller, String> {
        let mut trial = self.ctl.clone();
        match command {
            Command::Gain(g) => {
                let gr = trial.params().gr.unwrap_or(g);
                trial.set_gains(PositionGain::scalar(g), gr).map_err(|e| format!("refused by the controller: {e}"))?;
            }
            Command::Walls(list) => {
                trial.set_walls(list.as_slice()).map_err(|e| format!("refused by the controller: {e}"))?;
            }
            _ => {}
        }
        Ok(trial)
    }

    /// The loop took `c`: the shadow follows.
    pub fn commit(&mut self, c: &Checked) {
        if let Ok(ctl) = self.trial(c.command) {
            self.ctl = ctl;
        }
        if matches!(c.command, Command::Walls(_)) {
            self.fixtures = c.new.clone();
        }
    }
}

/// The master's damping at the stick that the fixtures' passivity is checked against: the one the
/// shipped fixtures were designed for (`teleop-core/data/walls/paper_cylinder.json`'s
/// `design.b`), never a payload's own claim.
fn design_damping() -> f64 {
    WallSetSpec::from_json(teleop_core::guidance::spec::PAPER_CYLINDER_JSON)
        .ok()
        .and_then(|s| s.design)
        .map_or(0.0, |d| d.b)
}

fn utf8(payload: &[u8]) -> Result<&str, String> {
    if payload.len() > MAX_PAYLOAD_BYTES {
        return Err(format!("a payload of {} bytes (at most {MAX_PAYLOAD_BYTES})", payload.len()));
    }
    std::str::from_utf8(payload).map_err(|e| format!("the payload is not UTF-8: {e}"))
}

fn json_object(payload: &[u8]) -> Result<Value, String> {
    let v: Value = serde_json::from_str(utf8(payload)?).map_err(|e| format!("the payload is not JSON: {e}"))?;
    if v.is_object() {
        Ok(v)
    } else {
        Err("the payload must be a JSON object".into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shadow() -> Shadow {
        Shadow::new(&Controller::from_defaults())
    }

    #[test]
    fn a_gain_in_the_fmus_range_passes_and_one_outside_is_refused_with_the_range() {
        let s = shadow();
        let ok = s.set(br#"{"name": "Gp", "value": 2}"#).unwrap();
        assert_eq!((ok.command, ok.old.clone(), ok.new.clone()), (Command::Gain(2.0), json!(1.0), json!(2.0)));
        let r = range_of::<ControllerParams>("gp");
        let e = s.set(br#"{"name": "Gp", "value": 1000}"#).unwrap_err();
        assert_eq!(e, format!("Gp = 1000 is outside its range [{}, {}]", r.min, r.max));
        for bad in [&br#"{"name": "Gp", "value": "2"}"#[..], b"[1]", b"\xff", br#"{"name": "Kp", "value": 1}"#] {
            assert!(s.set(bad).is_err(), "{}", String::from_utf8_lossy(bad));
        }
    }

    #[test]
    fn the_shipped_fixtures_pass_and_unreachable_or_active_ones_are_refused() {
        let s = shadow();
        let text = teleop_core::guidance::spec::PAPER_CYLINDER_JSON;
        let ok = s.fixtures(text.as_bytes()).unwrap();
        assert_eq!(ok.new, json!({ "count": 1 }));
        let far = text.replace("[0.357, 0.0, 0.182]", "[5.0, 0.0, 0.182]");
        assert!(s.fixtures(far.as_bytes()).unwrap_err().contains("beyond its reach"));
        let stiff = text.replace("\"k1\": 1000.0,", "\"k1\": 90000.0,");
        assert_ne!(stiff, text);
        assert!(s.fixtures(stiff.as_bytes()).unwrap_err().contains("not passive"));
    }
}
