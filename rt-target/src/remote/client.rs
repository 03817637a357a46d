//! The client side of the network commands (`teleop-rt set`, `teleop-rt fixtures`, ...): one
//! query to `teleop/<rig>/cmd/<verb>`, its reply. Credentials come from a zenoh config file
//! (`transport.auth.usrpwd.user` and `password`), never from the command line.

use std::time::{Duration, Instant};

use serde_json::Value;
use zenoh::Wait;

use super::verbs::{self, Verb};

/// Where and as whom.
#[derive(Clone, Debug)]
pub struct ClientOptions {
    /// Endpoints to connect to (added to the config's).
    pub connect: Vec<String>,
    /// A zenoh JSON5 config (mode, credentials).
    pub zenoh_config: Option<String>,
    /// `<rig>` of the keys.
    pub rig: String,
    /// How long to wait for the rig's commands to be reachable, and then for the reply.
    pub timeout: Duration,
}

/// The client's zenoh configuration: the file's, or a client of `connect`.
pub fn config(o: &ClientOptions) -> Result<zenoh::Config, String> {
    let mut c = match &o.zenoh_config {
        Some(path) => zenoh::Config::from_file(path).map_err(|e| format!("zenoh config {path}: {e}"))?,
        None => {
            let mut c = zenoh::Config::default();
            let set =
                |c: &mut zenoh::Config, k: &str, v: &str| c.insert_json5(k, v).map_err(|e| format!("zenoh {k}: {e}"));
            set(&mut c, "mode", "\"client\"")?;
            set(&mut c, "scouting/multicast/enabled", "false")?;
            c
        }
    };
    if !o.connect.is_empty() {
        let eps = serde_json::to_string(&o.connect).map_err(|e| e.to_string())?;
        c.insert_json5("connect/endpoints", &eps).map_err(|e| format!("zenoh connect/endpoints: {e}"))?;
    }
    Ok(c)
}

/// Sends `verb` with `payload` and returns the rig's reply (`accepted`, `why`, `value`,
/// `cycle`...).
pub fn send(o: &ClientOptions, verb: Verb, payload: Vec<u8>) -> Result<Value, String> {
    let c = config(o)?;
    // The user this client authenticates as, stated in the query for the audit.
    let user: Option<String> =
        c.get_json("transport/auth/usrpwd/user").ok().and_then(|s| serde_json::from_str(&s).ok()).flatten();
    let session = zenoh::open(c).wait().map_err(|e| format!("zenoh session: {e}"))?;
    let key = verbs::key(&o.rig, verb);
    let querier = session
        .declare_querier(key.clone())
        .timeout(o.timeout)
        .wait()
        .map_err(|e| format!("zenoh querier {key}: {e}"))?;
    let until = Instant::now() + o.timeout;
    while !querier.matching_status().wait().is_ok_and(|m| m.matching()) {
        if Instant::now() >= until {
            return Err(format!(
                "no rig answers on {key}: not reachable, or its access control does not let this user command it"
            ));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let mut get = querier.get().payload(payload);
    if let Some(u) = user {
        get = get.attachment(u);
    }
    let replies = get.wait().map_err(|e| format!("zenoh query {key}: {e}"))?;
    let reply = replies.recv().map_err(|_| format!("no reply on {key} within {:?}", o.timeout))?;
    let sample =
        reply.into_result().map_err(|e| format!("{key}: error reply: {}", e.payload().to_bytes().escape_ascii()))?;
    let text = sample.payload().to_bytes();
    serde_json::from_slice(&text).map_err(|e| format!("{key}: a reply that is not JSON: {e}"))
}
