//! Tuning the rig over the network, guarded: commands on zenoh queryables
//! `teleop/<rig>/cmd/{set,fixtures,reset,disable}`, each checked as the FMU checks its
//! parameters, let through only to the users zenoh's access control names, applied by the loop
//! between cycles and acknowledged with the cycle they took effect in, every one audited.
//!
//! - [`Request`], [`Ack`]: what crosses between the network thread and the loop (`Copy`, through
//!   preallocated rings: the loop neither allocates, locks nor logs for them);
//! - [`verbs`]: the commands, their names and what each asks of the loop;
//! - [`validate`]: the checks, the FMU's own ranges and the controller's own refusals;
//! - [`site`]: the zenoh configuration's access control and authentication, secure by default;
//! - [`audit`]: the audit trail (stderr and `teleop/<rig>/audit`), rate limited per user;
//! - [`queryable`]: the network thread;
//! - [`client`]: `teleop-rt set`, `teleop-rt fixtures`: a command and its reply.

#[cfg(feature = "telemetry")]
pub mod audit;
#[cfg(feature = "telemetry")]
pub mod client;
#[cfg(feature = "telemetry")]
pub mod queryable;
#[cfg(feature = "telemetry")]
pub mod site;
pub mod validate;
pub mod verbs;

use crate::rt::{ring, Consumer, Producer};
use crate::teleop::Command;

/// A command from the network, with the id its acknowledgement carries back.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Request {
    /// Chosen by the network thread, unique within a run.
    pub id: u32,
    /// What to do: one of the commands the network may give ([`Command::network_allowed`]).
    pub command: Command,
}

/// The loop's answer to a [`Request`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ack {
    /// The request's id.
    pub id: u32,
    /// The cycle the command took effect in (applied before that cycle's controller tick).
    pub cycle: u64,
    /// Why the loop refused it (`None`: in force).
    pub refused: Option<&'static str>,
    /// `G_p` in force after it (the first diagonal element of the mapping's gain).
    pub gp: f64,
    /// Fixtures in force after it.
    pub walls: usize,
}

/// Requests in flight at once: the network thread waits for each acknowledgement.
pub const RING_SLOTS: usize = 8;

/// The loop's ends of the rings: requests in, acks out.
pub type LoopEnds = (Consumer<Request>, Producer<Ack>);
/// The network thread's ends: requests out, acks in.
pub type NetEnds = (Producer<Request>, Consumer<Ack>);

/// Both ends of the request and ack rings.
pub fn rings() -> (LoopEnds, NetEnds) {
    let (rp, rc) = ring(RING_SLOTS);
    let (ap, ac) = ring(RING_SLOTS);
    ((rc, ap), (rp, ac))
}
