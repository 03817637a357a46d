//! The run's network commands: the guard of its zenoh configuration (secure by default), and
//! the thread serving `teleop/<rig>/cmd/**` on the telemetry's session.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use rt_target::outln;
use rt_target::remote::queryable::{self, RemoteReport, Setup};
use rt_target::remote::validate::Shadow;
use rt_target::remote::{site, Ack, Request};
use rt_target::rt::{Consumer, Producer};
use rt_target::telemetry::{publisher, Sinks};
use teleop_core::Controller;

/// Starts the network commands' thread for a run publishing through `sinks` (which then shares
/// its session with it). Refuses a listener beyond loopback when no access control guards it.
pub fn start(
    sinks: &mut Sinks,
    ctl: &Controller,
    (requests, acks): (Producer<Request>, Consumer<Ack>),
    wall_period_s: f64,
    done: Arc<AtomicBool>,
    log: bool,
) -> Result<JoinHandle<RemoteReport>, String> {
    let config = publisher::zenoh_config(sinks)?;
    let guard = site::guard(&config, &sinks.rig);
    let rig = sinks.rig.clone();
    match &guard.off {
        Some(why) => {
            let exposed = site::exposed(&config);
            if !exposed.is_empty() {
                return Err(format!(
                    "refused: listening on {} beyond loopback with {why}: start from data/zenoh-site.json5 \
                     (authentication and access control), or listen on loopback only",
                    exposed.join(", ")
                ));
            }
            outln!("teleop-rt: network commands off: {why}; every query on teleop/{rig}/cmd/** is refused");
        }
        None => outln!(
            "teleop-rt: network commands on teleop/{rig}/cmd/{{{}}} for {}",
            rt_target::remote::verbs::VERBS.map(|v| v.1).join(","),
            guard.operators.join(", ")
        ),
    }
    let (tx, rx) = std::sync::mpsc::channel();
    sinks.share_session = Some(tx);
    let setup = Setup {
        rig,
        guard,
        shadow: Shadow::new(ctl),
        // The loop takes a request at its next cycle; a slow-motion run's cycles are long.
        ack_timeout: Duration::from_secs_f64((100.0 * wall_period_s).max(1.0)),
        log,
    };
    queryable::spawn(setup, rx, requests, acks, done).map_err(|e| format!("network commands thread: {e}"))
}
