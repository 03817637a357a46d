//! The audit trail: every command, accepted or refused, on stderr and on `teleop/<rig>/audit`,
//! with the user, the old and new value and the cycle; and the per-user rate limit.
//!
//! zenoh 1.10 authenticates each peer (usrpwd) and applies the access control by its user, but
//! does not tell a queryable which user sent a query. The user audited is therefore derived:
//! the access control only lets the users it names ([`super::site::Guard::operators`]) reach
//! the commands, so a sole operator is the user; with several, the name the client states in
//! the query's attachment is taken when it is one of them (`user_verified: false` says it is a
//! claim among the authorised, not zenoh's word), else `one of: ...`.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use serde_json::{json, Value};

/// Commands one user may give per [`WINDOW`]; more are refused (and audited once a window).
pub const MAX_PER_WINDOW: u32 = 20;
/// The rate limit's window.
pub const WINDOW: Duration = Duration::from_secs(1);
/// The longest user name an attachment may state, bytes.
pub const MAX_USER_BYTES: usize = 64;

/// Who sent a command, as far as it can be told.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct User {
    /// The name (or `one of: a, b`).
    pub name: String,
    /// True when the access control names this user alone (zenoh's authentication says it).
    pub verified: bool,
}

/// The user of a query stating `claimed` (its attachment), given the authorised `operators`.
pub fn user(claimed: Option<&[u8]>, operators: &[String]) -> User {
    if let [only] = operators {
        return User { name: only.clone(), verified: true };
    }
    let claimed = claimed.filter(|c| c.len() <= MAX_USER_BYTES).and_then(|c| std::str::from_utf8(c).ok());
    match claimed.filter(|c| operators.iter().any(|o| o == c)) {
        Some(c) => User { name: c.to_owned(), verified: false },
        None if operators.is_empty() => User { name: "unauthenticated".into(), verified: false },
        None => User { name: format!("one of: {}", operators.join(", ")), verified: false },
    }
}

/// One audited command.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// Who.
    pub user: User,
    /// The verb (`set`, `fixtures`, ...), or the key suffix asked for when it is none.
    pub command: String,
    /// What it changes (a parameter, `fixtures`), if known.
    pub name: Option<String>,
    /// In force now.
    pub accepted: bool,
    /// Value before.
    pub old: Value,
    /// Value asked for (accepted: in force).
    pub new: Value,
    /// Cycle it took effect in.
    pub cycle: Option<u64>,
    /// Why refused.
    pub why: Option<String>,
    /// Commands of this user refused by the rate limit since its last audited one.
    pub suppressed: u64,
}

impl Entry {
    /// The reply to the querier.
    pub fn reply(&self) -> Value {
        json!({
            "accepted": self.accepted, "command": self.command, "name": self.name,
            "old": self.old, "value": self.new, "cycle": self.cycle, "why": self.why, "user": self.user.name,
        })
    }

    /// The `audit` payload with sequence number `seq`, `t` s after the start.
    pub fn payload(&self, seq: u64, t: f64) -> Value {
        json!({
            "seq": seq, "cycle": self.cycle.unwrap_or(0), "t": t, "t_wall_ns": teleop_telemetry::wall_clock_ns(),
            "user": self.user.name, "user_verified": self.user.verified, "command": self.command,
            "name": self.name, "accepted": self.accepted, "old": self.old, "new": self.new,
            "applied_cycle": self.cycle, "why": self.why, "suppressed": self.suppressed,
        })
    }

    /// The stderr line.
    pub fn line(&self) -> String {
        let what = self.name.as_deref().map_or(String::new(), |n| format!(" {n}"));
        let outcome = match (&self.why, self.cycle) {
            (Some(why), _) => format!("REFUSED: {why}"),
            (None, Some(c)) => format!("accepted, in force from cycle {c}"),
            (None, None) => "accepted".into(),
        };
        let suppressed = if self.suppressed > 0 {
            format!(" ({} more refused by the rate limit)", self.suppressed)
        } else {
            "".into()
        };
        format!(
            "audit: user={}{} {}{what} {} -> {}: {outcome}{suppressed}",
            self.user.name,
            if self.user.verified { "" } else { " (claimed)" },
            self.command,
            self.old,
            self.new
        )
    }
}

/// The per-user rate limit.
#[derive(Debug, Default)]
pub struct Limiter {
    users: HashMap<String, (Instant, u32, u64)>,
}

/// What the limiter says of one command.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Within the limit; `suppressed` commands were refused since the last audited one.
    Pass {
        /// Refused and not audited since.
        suppressed: u64,
    },
    /// Over it: refuse, and audit it (the first of a window)...
    RefuseAudited,
    /// ...or refuse silently (counted, audited with the next one).
    RefuseQuietly,
}

impl Limiter {
    /// Counts a command of `user` at `now`.
    pub fn check(&mut self, user: &str, now: Instant) -> Verdict {
        // A flood of made-up names cannot grow the table without bound.
        if self.users.len() > 1024 {
            self.users.retain(|_, (start, _, _)| now.duration_since(*start) < WINDOW);
        }
        let (start, count, suppressed) = self.users.entry(user.to_owned()).or_insert((now, 0, 0));
        if now.duration_since(*start) >= WINDOW {
            (*start, *count) = (now, 0);
        }
        *count += 1;
        if *count <= MAX_PER_WINDOW {
            Verdict::Pass { suppressed: std::mem::take(suppressed) }
        } else if *count == MAX_PER_WINDOW + 1 {
            Verdict::RefuseAudited
        } else {
            *suppressed += 1;
            Verdict::RefuseQuietly
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sole_operator_is_the_user_and_a_claim_counts_only_among_the_authorised() {
        let one = vec!["alice".to_string()];
        assert_eq!(user(Some(b"mallory"), &one), User { name: "alice".into(), verified: true });
        let two = vec!["alice".to_string(), "bob".to_string()];
        assert_eq!(user(Some(b"bob"), &two), User { name: "bob".into(), verified: false });
        assert_eq!(user(Some(b"mallory"), &two).name, "one of: alice, bob");
        assert_eq!(user(None, &[]).name, "unauthenticated");
    }

    #[test]
    fn the_rate_limit_refuses_past_its_count_and_audits_one_refusal_a_window() {
        let mut l = Limiter::default();
        let t0 = Instant::now();
        for _ in 0..MAX_PER_WINDOW {
            assert_eq!(l.check("a", t0), Verdict::Pass { suppressed: 0 });
        }
        assert_eq!(l.check("a", t0), Verdict::RefuseAudited);
        assert_eq!(l.check("a", t0), Verdict::RefuseQuietly);
        assert_eq!(l.check("b", t0), Verdict::Pass { suppressed: 0 }, "per user");
        assert_eq!(l.check("a", t0 + WINDOW), Verdict::Pass { suppressed: 1 });
    }
}
