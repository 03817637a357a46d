//! What reaches the loop from outside: the operator's switches (from the script or from
//! commands), commands typed on stdin, and scheduled fault injections. Parsing happens off the
//! loop (at start-up or on the stdin thread); the loop only sees small `Copy` values.

use super::config::{OperatorSettings, SafetySettings};
use super::state::TeleopState;
use crate::bus::description::BusDescription;
use teleop_core::guidance::{WallSetSpec, WallSpecList};

/// The longest stdin command line, bytes; a longer one is refused (whole) and skipped.
pub const MAX_LINE_BYTES: usize = 4096;

/// The operator's switches.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OperatorInputs {
    /// Enable switch.
    pub enable: bool,
    /// Deadman (held while teleoperating).
    pub deadman: bool,
    /// Clutch (held to move the master without the slave).
    pub clutch: bool,
}

/// A fault to inject into the buses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Injection {
    /// Cut node `0`'s cable (both directions).
    Silence(u8),
    /// Reconnect it.
    Restore(u8),
    /// Damage the next `count` received frames with this identifier.
    Corrupt {
        /// CAN identifier.
        id: u32,
        /// Frames.
        count: u32,
    },
    /// Bus `0` goes bus-off.
    BusOff(u8),
    /// Bus `0` recovers.
    BusOn(u8),
}

/// A command to the loop.
///
/// `Copy`, fixture set included (about 1.2 KB): the loop takes commands from a preallocated
/// ring and must neither allocate nor free, so a boxed fixture set (which the loop would drop)
/// is no option; 64 slots of the ring cost some 80 KB, once, at the start.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Command {
    /// Enable switch on or off (takes over from the script).
    Enable(bool),
    /// Deadman pressed or released (takes over from the script).
    Deadman(bool),
    /// Clutch pressed or released (takes over from the script).
    Clutch(bool),
    /// Fault reset.
    Reset,
    /// Position gain `G_p` (and `G_r`, when it follows `G_p`).
    Gain(f64),
    /// Inject a fault now.
    Inject(Injection),
    /// Replace the virtual fixtures (a wall-set file's walls, checked; empty: none).
    Walls(WallSpecList),
    /// End the run (as Ctrl-C).
    Quit,
}

/// The fixtures of a wall-set file (`teleop-core/data/walls/*.json`), checked as the controller
/// will build them; errors name the file.
pub fn load_walls(path: &str) -> Result<WallSpecList, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("fixtures `{path}`: {e}"))?;
    let spec = WallSetSpec::from_json(&text).map_err(|e| format!("fixtures `{path}`: {e}"))?;
    spec.build().map_err(|e| format!("fixtures `{path}`: {e}"))?;
    Ok(spec.walls)
}

fn number<T: std::str::FromStr>(s: &str, what: &str) -> Result<T, String> {
    let t = s.trim();
    let parsed = match t.strip_prefix("0x").or_else(|| t.strip_prefix("0X")) {
        Some(hex) => u64::from_str_radix(hex, 16).ok().and_then(|v| v.to_string().parse().ok()),
        None => t.parse().ok(),
    };
    parsed.ok_or_else(|| format!("{what}: `{s}` is not a number"))
}

impl Injection {
    /// Parses `silence:NODE`, `restore:NODE`, `corrupt:ID[,N]`, `bus-off[:BUS]`, `bus-on[:BUS]`.
    pub fn parse(s: &str) -> Result<Injection, String> {
        let (what, arg) = s.split_once(':').map_or((s, None), |(a, b)| (a, Some(b)));
        let need = |w: &str| arg.ok_or_else(|| format!("`{w}` needs an argument (`{w}:...`)"));
        Ok(match what {
            "silence" => Injection::Silence(number(need(what)?, "node")?),
            "restore" => Injection::Restore(number(need(what)?, "node")?),
            "corrupt" => {
                let a = need(what)?;
                let (id, count) = a.split_once(',').unwrap_or((a, "1"));
                Injection::Corrupt { id: number(id, "CAN id")?, count: number(count, "count")? }
            }
            "bus-off" => Injection::BusOff(arg.map_or(Ok(0), |a| number(a, "bus"))?),
            "bus-on" => Injection::BusOn(arg.map_or(Ok(0), |a| number(a, "bus"))?),
            _ => return Err(format!("unknown fault `{what}` (silence, restore, corrupt, bus-off, bus-on)")),
        })
    }

    /// Parses `FAULT@T` (`T` in seconds after the start), as `--inject` takes it.
    pub fn parse_scheduled(s: &str) -> Result<(f64, Injection), String> {
        let (what, at) = s.rsplit_once('@').ok_or_else(|| format!("`{s}`: expected FAULT@SECONDS"))?;
        let t: f64 = number(at, "time")?;
        super::ranges::RUN_TIME_S.check(&format!("`{s}`: the time"), t)?;
        Ok((t, Injection::parse(what)?))
    }
}

impl Injection {
    /// Refuses an injection naming a node or a bus that `desc` does not have (or an identifier
    /// that is no CAN identifier), with a message saying what there is.
    pub fn check(&self, desc: &BusDescription) -> Result<(), String> {
        let nodes = desc.node_ids();
        let node_ok = |n: u8| {
            if nodes.contains(&n) {
                Ok(())
            } else {
                Err(format!("`{self}`: no node {n} in the bus description (nodes: {nodes:?})"))
            }
        };
        match *self {
            Injection::Silence(n) | Injection::Restore(n) => node_ok(n),
            Injection::Corrupt { id, count } => {
                if id > crate::bus::frame::MAX_EXTENDED_ID {
                    return Err(format!("`{self}`: {id:#x} is not a CAN identifier"));
                }
                if count == 0 {
                    return Err(format!("`{self}`: corrupts no frame (count 0)"));
                }
                // A CANopen identifier of a node service carries the node id in its low 7 bits.
                let node = (id & 0x7F) as u8;
                if id <= 0x7FF && id & 0x780 != 0 && node != 0 {
                    node_ok(node)?;
                }
                Ok(())
            }
            Injection::BusOff(b) | Injection::BusOn(b) => {
                if usize::from(b) < desc.buses.len() {
                    Ok(())
                } else {
                    Err(format!(
                        "`{self}`: no bus {b} (the description has {}: 0..{})",
                        desc.buses.len(),
                        desc.buses.len()
                    ))
                }
            }
        }
    }

    /// True for a fault that, made while the rig runs, owes a safe stop within
    /// [`Injection::reaction_bound_cycles`]: a silence, a bus-off, and a corruption of more
    /// feedback frames (TPDOs) in a row than the feedback timeout tolerates. A restore, a bus-on
    /// or a shorter corruption owes none.
    pub fn owes_safe_stop(&self, s: &SafetySettings) -> bool {
        match *self {
            Injection::Silence(_) | Injection::BusOff(_) => true,
            Injection::Corrupt { id, count } => {
                count > s.feedback_timeout_cycles
                    && matches!(crate::canopen::cob::Cob::classify(id), crate::canopen::cob::Cob::Tpdo(..))
            }
            Injection::Restore(_) | Injection::BusOn(_) => false,
        }
    }

    /// The bound of the reaction to a fault that cuts a drive's feedback: the safety monitor
    /// counts `feedback_timeout_cycles` cycles without it, and stops in the next.
    pub fn reaction_bound_cycles(s: &SafetySettings) -> u32 {
        s.feedback_timeout_cycles + 1
    }
}

impl core::fmt::Display for Injection {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Injection::Silence(n) => write!(f, "silence:{n}"),
            Injection::Restore(n) => write!(f, "restore:{n}"),
            Injection::Corrupt { id, count } => write!(f, "corrupt:{id:#x},{count}"),
            Injection::BusOff(b) => write!(f, "bus-off:{b}"),
            Injection::BusOn(b) => write!(f, "bus-on:{b}"),
        }
    }
}

impl Command {
    /// Parses one line of stdin as it came (bytes, without or with its `\n`): refuses a line
    /// that is not UTF-8 or longer than [`MAX_LINE_BYTES`], with a message showing it; `Ok(None)`
    /// for a blank line.
    pub fn parse_line(bytes: &[u8]) -> Result<Option<Command>, String> {
        if bytes.len() > MAX_LINE_BYTES {
            return Err(format!("a line of {} bytes refused (at most {MAX_LINE_BYTES})", bytes.len()));
        }
        let line = std::str::from_utf8(bytes).map_err(|e| {
            format!("a line that is not UTF-8 refused ({e}): `{}`", String::from_utf8_lossy(bytes).trim_end())
        })?;
        if line.trim().is_empty() {
            return Ok(None);
        }
        Command::parse(line).map(Some)
    }

    /// Parses a stdin line: `enable`, `disable`, `deadman on|off`, `clutch on|off`, `reset`,
    /// `gain G`, `inject FAULT`, `walls FILE|none`, `quit` (`walls` reads and checks the file
    /// here, in the reader's thread, never in the loop).
    pub fn parse(line: &str) -> Result<Command, String> {
        let mut words = line.split_whitespace();
        let verb = words.next().unwrap_or("");
        let arg = words.next();
        let on_off = |a: Option<&str>| match a {
            Some("on") | Some("1") | None => Ok(true),
            Some("off") | Some("0") => Ok(false),
            Some(x) => Err(format!("`{x}`: expected on or off")),
        };
        Ok(match verb {
            "enable" => Command::Enable(true),
            "disable" => Command::Enable(false),
            "deadman" => Command::Deadman(on_off(arg)?),
            "clutch" => Command::Clutch(on_off(arg)?),
            "reset" => Command::Reset,
            "gain" | "gp" => {
                let g: f64 = number(arg.unwrap_or(""), "gain")?;
                if !(g.is_finite() && g > 0.0) {
                    return Err("the gain must be finite and > 0".into());
                }
                Command::Gain(g)
            }
            "inject" => Command::Inject(Injection::parse(arg.unwrap_or(""))?),
            "walls" | "fixtures" => match arg {
                Some("none") => Command::Walls(WallSpecList::EMPTY),
                Some(path) => Command::Walls(load_walls(path)?),
                None => return Err("`walls` needs a wall-set file (or `none`)".into()),
            },
            "quit" | "exit" => Command::Quit,
            _ => return Err(format!("unknown command `{verb}` (enable, disable, deadman on|off, clutch on|off, reset, gain G, inject FAULT, walls FILE|none, quit)")),
        })
    }
}

/// The scripted operator: the enable switch at a fixed time, the deadman some time after the
/// rig is aligned, the clutch periodically while enabled.
#[derive(Clone, Copy, Debug)]
pub struct OperatorScript {
    settings: OperatorSettings,
    aligned_at: Option<f64>,
    enabled_at: Option<f64>,
}

impl OperatorScript {
    /// A script with these timings.
    pub fn new(settings: OperatorSettings) -> OperatorScript {
        OperatorScript { settings, aligned_at: None, enabled_at: None }
    }

    /// The switches at `t` s, given the rig's state.
    pub fn inputs(&mut self, t: f64, state: TeleopState) -> OperatorInputs {
        let s = &self.settings;
        let enable = t >= s.enable_at_s;
        match state {
            TeleopState::Aligned => {
                self.aligned_at.get_or_insert(t);
                self.enabled_at = None;
            }
            TeleopState::Enabled => {
                self.enabled_at.get_or_insert(t);
            }
            _ => {
                self.aligned_at = None;
                self.enabled_at = None;
            }
        }
        let deadman = match (state, self.aligned_at) {
            (TeleopState::Aligned | TeleopState::Enabled, Some(a)) => t - a >= s.deadman_after_aligned_s,
            _ => false,
        };
        let clutch = self.enabled_at.is_some_and(|e| {
            let since = t - e - s.clutch_after_enabled_s;
            since >= 0.0 && s.clutch_period_s > 0.0 && since % s.clutch_period_s < s.clutch_hold_s
        });
        OperatorInputs { enable, deadman, clutch }
    }
}
