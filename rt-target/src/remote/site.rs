//! Whether the network may command the rig: only under zenoh's own authentication
//! (`transport.auth.usrpwd` with a credentials file) and access control (`access_control`
//! naming who may query `teleop/<rig>/cmd/**`). Without both the write path is off: every
//! command is answered "refused", and a listener beyond loopback is refused at start.

use serde_json::Value;
use zenoh::key_expr::KeyExpr;

/// What the zenoh configuration allows the network.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Guard {
    /// The users the access control lets query the rig's commands (its `usernames` subjects).
    /// Empty: the write path is off.
    pub operators: Vec<String>,
    /// Why the write path is off (`None`: on).
    pub off: Option<String>,
}

impl Guard {
    /// The write path is on.
    pub fn on(&self) -> bool {
        self.off.is_none()
    }
}

/// The refusal of every command while the write path is off.
pub const NO_ACCESS_CONTROL: &str = "no access control configured";

/// The guard of zenoh configuration `config` for rig `rig`.
pub fn guard(config: &zenoh::Config, rig: &str) -> Guard {
    match operators(config, rig) {
        Ok(operators) => Guard { operators, off: None },
        Err(why) => Guard { operators: vec![], off: Some(format!("{NO_ACCESS_CONTROL} ({why})")) },
    }
}

fn section(config: &zenoh::Config, key: &str) -> Value {
    config.get_json(key).ok().and_then(|s| serde_json::from_str(&s).ok()).unwrap_or(Value::Null)
}

/// The usernames the access control allows to query the commands of `rig`, or why none.
fn operators(config: &zenoh::Config, rig: &str) -> Result<Vec<String>, String> {
    let usrpwd = section(config, "transport/auth/usrpwd");
    if usrpwd.get("dictionary_file").and_then(Value::as_str).is_none() {
        return Err("the zenoh config has no transport.auth.usrpwd.dictionary_file".into());
    }
    let acl = section(config, "access_control");
    if acl.get("enabled") != Some(&Value::Bool(true)) {
        return Err("the zenoh config's access_control is not enabled".into());
    }
    if acl.get("default_permission").and_then(Value::as_str) != Some("deny") {
        return Err("the zenoh config's access_control.default_permission must be \"deny\"".into());
    }
    let commands = KeyExpr::try_from(format!("teleop/{rig}/cmd/**")).map_err(|e| e.to_string())?;
    let list = |v: &Value, k: &str| v.get(k).and_then(Value::as_array).cloned().unwrap_or_default();
    let strings = |v: &Value, k: &str| -> Vec<String> {
        list(v, k).iter().filter_map(Value::as_str).map(str::to_owned).collect()
    };
    // Rules that allow a query on the commands' keys.
    let rules: Vec<String> = list(&acl, "rules")
        .iter()
        .filter(|r| r.get("permission").and_then(Value::as_str) == Some("allow"))
        .filter(|r| strings(r, "messages").iter().any(|m| m == "query"))
        .filter(|r| {
            strings(r, "key_exprs").iter().any(|k| KeyExpr::try_from(k.as_str()).is_ok_and(|k| k.intersects(&commands)))
        })
        .filter_map(|r| r.get("id").and_then(Value::as_str).map(str::to_owned))
        .collect();
    let subjects = list(&acl, "subjects");
    let mut users = Vec::new();
    for p in list(&acl, "policies") {
        if !strings(&p, "rules").iter().any(|r| rules.contains(r)) {
            continue;
        }
        for id in strings(&p, "subjects") {
            let Some(s) = subjects.iter().find(|s| s.get("id").and_then(Value::as_str) == Some(&id)) else { continue };
            let names = strings(s, "usernames");
            if names.is_empty() {
                // A subject by interface or zid alone names no user: the audit could not say who.
                return Err(format!("subject `{id}` may command the rig but names no usernames"));
            }
            users.extend(names);
        }
    }
    users.sort();
    users.dedup();
    if users.is_empty() {
        return Err(format!("no user may query teleop/{rig}/cmd/** under its access_control"));
    }
    Ok(users)
}

/// Whether zenoh endpoint `ep` (`tcp/127.0.0.1:7447`, `tcp/[::1]:7447`) is on loopback.
pub fn loopback(ep: &str) -> bool {
    let addr = ep.split_once('/').map_or(ep, |(_, a)| a);
    let addr = addr.split(['#', '?']).next().unwrap_or("");
    let host = match addr.strip_prefix('[') {
        Some(rest) => rest.split(']').next().unwrap_or(""),
        None => addr.rsplit_once(':').map_or(addr, |(h, _)| h),
    };
    host == "localhost" || host.parse::<std::net::IpAddr>().is_ok_and(|ip| ip.is_loopback())
}

/// The listen endpoints of `config` beyond loopback.
pub fn exposed(config: &zenoh::Config) -> Vec<String> {
    let eps = section(config, "listen/endpoints");
    // A mode-keyed list (`{peer: [...], router: [...]}`) counts all its modes.
    let all: Vec<Value> = match eps {
        Value::Array(a) => a,
        Value::Object(m) => m.into_values().filter_map(|v| v.as_array().cloned()).flatten().collect(),
        _ => vec![],
    };
    all.iter().filter_map(Value::as_str).filter(|e| !loopback(e)).map(str::to_owned).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const SITE: &str = include_str!("../../data/zenoh-site.json5");

    fn site(rig: &str) -> Guard {
        guard(&zenoh::Config::from_json5(SITE).unwrap(), rig)
    }

    #[test]
    fn the_site_example_lets_its_operators_command_and_nobody_else() {
        let g = site("rig1");
        assert_eq!((g.operators.clone(), g.on()), (vec!["operator".to_string()], true), "{g:?}");
    }

    #[test]
    fn without_authentication_or_access_control_the_write_path_is_off() {
        let g = guard(&zenoh::Config::default(), "rig1");
        assert!(!g.on() && g.off.unwrap().starts_with(NO_ACCESS_CONTROL));
        let mut c = zenoh::Config::from_json5(SITE).unwrap();
        c.insert_json5("access_control/enabled", "false").unwrap();
        assert!(!guard(&c, "rig1").on());
        let mut c = zenoh::Config::from_json5(SITE).unwrap();
        c.insert_json5("access_control/default_permission", "\"allow\"").unwrap();
        assert!(!guard(&c, "rig1").on());
    }

    #[test]
    fn loopback_endpoints_are_told_from_exposed_ones() {
        for ep in ["tcp/127.0.0.1:7447", "tcp/[::1]:7447", "tcp/localhost:1", "tcp/127.0.0.2:7447#iface=lo"] {
            assert!(loopback(ep), "{ep}");
        }
        for ep in ["tcp/0.0.0.0:7447", "tcp/[::]:7447", "tcp/192.0.2.10:7447", "tcp/rig.example:7447"] {
            assert!(!loopback(ep), "{ep}");
        }
    }
}
