//! The network thread: one queryable on `teleop/<rig>/cmd/**` on the telemetry's zenoh session
//! (zenoh's authentication and access control guard it before a query gets here), each query
//! checked, handed to the loop, acknowledged, answered and audited. Never the loop's thread.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Receiver;
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serde_json::{json, Value};
use zenoh::bytes::Encoding;
use zenoh::query::Query;
use zenoh::Wait;

use super::audit::{self, Entry, Limiter, Verdict};
use super::site::Guard;
use super::validate::{Checked, Shadow};
use super::verbs::{Verb, CMD_PREFIX};
use super::{Ack, Request};
use crate::rt::{Consumer, Producer};
use crate::teleop::Command;

/// What the thread needs besides the rings.
pub struct Setup {
    /// `<rig>` of the keys.
    pub rig: String,
    /// Who may command (empty: nobody, every command refused).
    pub guard: Guard,
    /// The controller the loop starts with.
    pub shadow: Shadow,
    /// How long to wait for the loop's acknowledgement.
    pub ack_timeout: Duration,
    /// Log each audit entry to stderr.
    pub log: bool,
}

/// What the thread did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RemoteReport {
    /// Commands accepted.
    pub accepted: u64,
    /// Commands refused.
    pub refused: u64,
}

struct Net {
    setup: Setup,
    requests: Producer<Request>,
    acks: Consumer<Ack>,
    limiter: Limiter,
    next_id: u32,
    seq: u64,
    started: Instant,
    report: RemoteReport,
}

/// Starts the thread: it waits for the telemetry's session on `sessions` (none: it ends), serves
/// until `done` is set.
pub fn spawn(
    setup: Setup,
    sessions: Receiver<zenoh::Session>,
    requests: Producer<Request>,
    acks: Consumer<Ack>,
    done: Arc<AtomicBool>,
) -> std::io::Result<JoinHandle<RemoteReport>> {
    std::thread::Builder::new().name("remote".into()).spawn(move || {
        let Ok(session) = sessions.recv() else { return RemoteReport::default() };
        let rig = setup.rig.clone();
        let key = format!("teleop/{rig}/{CMD_PREFIX}/**");
        let queryable = match session.declare_queryable(key.clone()).wait() {
            Ok(q) => q,
            Err(e) => {
                crate::errln!("teleop-rt: network commands: queryable {key}: {e}");
                return RemoteReport::default();
            }
        };
        let audit_key = teleop_telemetry::key(&rig, teleop_telemetry::Key::Audit);
        let publisher = session.declare_publisher(audit_key).encoding(Encoding::APPLICATION_JSON).wait().ok();
        let mut net = Net {
            setup,
            requests,
            acks,
            limiter: Limiter::default(),
            next_id: 1,
            seq: 0,
            started: Instant::now(),
            report: RemoteReport::default(),
        };
        while !done.load(Ordering::Acquire) {
            match queryable.recv_timeout(Duration::from_millis(50)) {
                Ok(Some(query)) => {
                    let (entry, audited) = net.handle(&query);
                    let reply = entry.reply().to_string();
                    let _ = query.reply(query.key_expr().clone(), reply).encoding(Encoding::APPLICATION_JSON).wait();
                    if audited {
                        net.audit(&entry, publisher.as_ref());
                    }
                }
                Ok(None) => {}
                Err(_) => break,
            }
        }
        net.report
    })
}

impl Net {
    /// The entry of `query` (its outcome), and whether to audit it (the rate limit silences
    /// all but one refusal a window).
    fn handle(&mut self, query: &Query) -> (Entry, bool) {
        let prefix = format!("teleop/{}/{CMD_PREFIX}/", self.setup.rig);
        let key = query.key_expr().as_str();
        let asked = key.strip_prefix(&prefix).unwrap_or(key);
        let verb = Verb::from_name(asked);
        let claimed = query.attachment().map(|a| a.to_bytes().into_owned());
        let mut e = Entry {
            user: audit::user(claimed.as_deref(), &self.setup.guard.operators),
            command: verb.map_or_else(|| asked.chars().take(64).collect(), |v| v.name().to_owned()),
            name: None,
            accepted: false,
            old: Value::Null,
            new: Value::Null,
            cycle: None,
            why: None,
            suppressed: 0,
        };
        let audited = match self.limiter.check(&e.user.name, Instant::now()) {
            Verdict::Pass { suppressed } => {
                e.suppressed = suppressed;
                true
            }
            v => {
                e.why = Some(format!("rate limit: at most {} commands a second per user", audit::MAX_PER_WINDOW));
                self.report.refused += 1;
                return (e, v == Verdict::RefuseAudited);
            }
        };
        let payload = query.payload().map(|p| p.to_bytes().into_owned()).unwrap_or_default();
        match self.check(verb, asked, &payload) {
            Ok(c) => self.apply(&mut e, c),
            Err(why) => e.why = Some(why),
        }
        if e.accepted {
            self.report.accepted += 1;
        } else {
            self.report.refused += 1;
        }
        (e, audited)
    }

    fn check(&self, verb: Option<Verb>, asked: &str, payload: &[u8]) -> Result<Checked, String> {
        if let Some(why) = &self.setup.guard.off {
            return Err(why.clone());
        }
        let none = |v: Verb| {
            if payload.is_empty() {
                Ok(())
            } else {
                Err(format!("`{}` takes no payload", v.name()))
            }
        };
        match verb {
            None if asked == "enable" => {
                Err("the network cannot enable the rig: that is the local enable switch's".into())
            }
            None => Err(format!("unknown command `{}` ({})", asked.escape_debug(), Verb::names())),
            Some(Verb::Set) => self.setup.shadow.set(payload),
            Some(Verb::Fixtures) => self.setup.shadow.fixtures(payload),
            Some(v @ Verb::Reset) => none(v).map(|()| Checked {
                command: Command::Reset,
                what: "fault".into(),
                old: Value::Null,
                new: json!("reset"),
            }),
            Some(v @ Verb::Disable) => none(v).map(|()| Checked {
                command: Command::Enable(false),
                what: "enable".into(),
                old: Value::Null,
                new: json!(false),
            }),
        }
    }

    /// Hands `c` to the loop and waits for its acknowledgement.
    fn apply(&mut self, e: &mut Entry, c: Checked) {
        e.name = Some(c.what.clone());
        (e.old, e.new) = (c.old.clone(), c.new.clone());
        let id = self.next_id;
        self.next_id = self.next_id.wrapping_add(1);
        if !self.requests.push(Request { id, command: c.command }) {
            e.why = Some("the rig is busy with other commands; try again".into());
            return;
        }
        let deadline = Instant::now() + self.setup.ack_timeout;
        let ack = loop {
            if let Some(a) = std::iter::from_fn(|| self.acks.pop()).find(|a| a.id == id) {
                break Some(a);
            }
            if Instant::now() >= deadline {
                break None;
            }
            std::thread::sleep(Duration::from_micros(200));
        };
        let Some(ack) = ack else {
            e.why = Some("the loop did not acknowledge in time (it is stopping, or stalled)".into());
            return;
        };
        e.cycle = Some(ack.cycle);
        if let Some(why) = ack.refused {
            e.why = Some(why.into());
            return;
        }
        e.accepted = true;
        match c.command {
            Command::Gain(_) => e.new = json!(ack.gp),
            Command::Walls(_) => e.new = json!({ "count": ack.walls }),
            _ => {}
        }
        self.setup.shadow.commit(&c);
    }

    fn audit(&mut self, e: &Entry, publisher: Option<&zenoh::pubsub::Publisher<'_>>) {
        if self.setup.log {
            crate::errln!("teleop-rt: {}", e.line());
        }
        let v = e.payload(self.seq, self.started.elapsed().as_secs_f64());
        self.seq += 1;
        if let Some(p) = publisher {
            let _ = p.put(v.to_string()).wait();
        }
    }
}
