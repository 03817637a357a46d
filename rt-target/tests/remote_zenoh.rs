//! Network commands end to end: the real `teleop-rt` (its virtual rig) started from the shipped
//! site configuration (`data/zenoh-site.json5`: zenoh's user/password authentication and access
//! control), with credentials this test writes into a temp dir, on a free loopback port; the
//! clients are `teleop-rt set` and plain zenoh sessions. An unauthenticated peer and an
//! authenticated user outside the ACL cannot reach the commands; the operator's `set Gp 2`
//! takes effect without a jump of the slave's target (read from the telemetry); bad values and
//! 1000 random payloads are refused and change nothing; the network cannot enable the rig.
#![cfg(feature = "telemetry")]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;
use zenoh::Wait;

const BIN: &str = env!("CARGO_BIN_EXE_teleop-rt");
const SITE: &str = include_str!("../data/zenoh-site.json5");
const SETTINGS: &str = include_str!("../data/teleop.json");

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

struct Rig {
    child: Child,
    dir: PathBuf,
    endpoint: String,
}

impl Rig {
    /// Its stdout and stderr so far.
    fn output(&self) -> (String, String) {
        let read = |f: &str| std::fs::read_to_string(self.dir.join(f)).unwrap_or_default();
        (read("stdout.txt"), read("stderr.txt"))
    }

    /// Stops it (SIGINT: the safe stop and the exit report), and its stdout and stderr.
    fn stop(mut self) -> (String, String) {
        let _ = Command::new("kill").args(["-INT", &self.child.id().to_string()]).status();
        let _ = self.child.wait();
        self.output()
    }
}

impl Drop for Rig {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// A client config for `user` (None: no credentials).
fn client_config(dir: &Path, endpoint: &str, user: Option<(&str, &str)>) -> PathBuf {
    let auth = user.map_or(String::new(), |(u, p)| {
        format!(r#", transport: {{ auth: {{ usrpwd: {{ user: "{u}", password: "{p}" }} }} }}"#)
    });
    let path = dir.join(format!("client-{}.json5", user.map_or("anonymous", |u| u.0)));
    let text = format!(
        r#"{{ mode: "client", connect: {{ endpoints: ["{endpoint}"] }}, scouting: {{ multicast: {{ enabled: false }} }}{auth} }}"#
    );
    std::fs::write(&path, text).unwrap();
    path
}

/// The rig, from the site example with this test's credentials and port, every cycle's sample
/// published; `None` when the port was taken meanwhile.
fn start(tag: &str) -> Option<Rig> {
    let dir = std::env::temp_dir().join(format!("teleop-remote-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let creds = dir.join("credentials.txt");
    std::fs::write(&creds, "operator:op-secret\nviewer:view-secret\n").unwrap();
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let site = SITE
        .replace("/etc/teleop/zenoh-credentials.txt", creds.to_str().unwrap())
        .replace("tcp/0.0.0.0:7447", &endpoint);
    assert_ne!(site, SITE);
    std::fs::write(dir.join("site.json5"), site).unwrap();
    let settings = SETTINGS.replace("\"decimation\": 10", "\"decimation\": 1");
    assert_ne!(settings, SETTINGS);
    std::fs::write(dir.join("teleop.json"), settings).unwrap();
    let child = Command::new(BIN)
        .args(["--duration", "40", "--rig", "rig1", "--config"])
        .arg(dir.join("teleop.json"))
        .arg("--zenoh-config")
        .arg(dir.join("site.json5"))
        .stdin(Stdio::null())
        // Files, not pipes: a pipe nobody reads would stall the rig's logging.
        .stdout(std::fs::File::create(dir.join("stdout.txt")).unwrap())
        .stderr(std::fs::File::create(dir.join("stderr.txt")).unwrap())
        .spawn()
        .unwrap();
    let mut rig = Rig { child, dir, endpoint };
    std::thread::sleep(Duration::from_millis(800));
    if rig.child.try_wait().unwrap().is_some() {
        let (out, err) = rig.output();
        assert!(out.contains("zenoh session"), "{out}\n{err}");
        return None;
    }
    Some(rig)
}

fn rig(tag: &str) -> Rig {
    (0..3).find_map(|_| start(tag)).expect("teleop-rt could listen on one of three free ports")
}

fn client(rig: &Rig, config: &Path, args: &[&str]) -> (Output, Value) {
    let out = Command::new(BIN)
        .args(args)
        .args(["--rig", "rig1", "--timeout", "3", "--zenoh-config"])
        .arg(config)
        .output()
        .unwrap();
    let _ = &rig.endpoint;
    let v = String::from_utf8_lossy(&out.stdout).lines().find_map(|l| serde_json::from_str(l).ok()).unwrap_or_default();
    (out, v)
}

fn session(config: &Path) -> zenoh::Session {
    zenoh::open(zenoh::Config::from_file(config).unwrap()).wait().expect("zenoh session")
}

fn query(s: &zenoh::Session, key: &str, payload: Vec<u8>) -> Option<Value> {
    let replies = s.get(key).payload(payload).timeout(Duration::from_secs(3)).wait().unwrap();
    let r = replies.recv().ok()?.into_result().ok()?;
    serde_json::from_slice(&r.payload().to_bytes()).ok()
}

/// The latest payload of telemetry key `suffix`, waiting up to 5 s for one matching `f`.
fn telemetry(
    sub: &zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    f: impl Fn(&str, &Value) -> bool,
) -> Vec<(String, Value)> {
    let until = Instant::now() + Duration::from_secs(5);
    let mut got = vec![];
    while Instant::now() < until {
        if let Ok(Some(s)) = sub.recv_timeout(Duration::from_millis(100)) {
            let v: Value = serde_json::from_slice(&s.payload().to_bytes()).unwrap();
            let k = s.key_expr().as_str().to_owned();
            let done = f(&k, &v);
            got.push((k, v));
            if done {
                break;
            }
        }
    }
    got
}

#[test]
fn only_the_operator_reaches_the_commands_and_a_gain_takes_effect_without_a_jump() {
    let rig = rig("gain");
    let operator = client_config(&rig.dir, &rig.endpoint, Some(("operator", "op-secret")));
    let viewer = client_config(&rig.dir, &rig.endpoint, Some(("viewer", "view-secret")));
    let anonymous = client_config(&rig.dir, &rig.endpoint, None);
    let wrong = {
        let p = rig.dir.join("client-wrong.json5");
        std::fs::write(&p, std::fs::read_to_string(&operator).unwrap().replace("op-secret", "guess")).unwrap();
        p
    };

    // No credentials, or wrong ones: no session with the rig, no reply.
    for c in [&anonymous, &wrong] {
        let (out, _) = client(&rig, c, &["set", "Gp", "2"]);
        assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    }
    // Authenticated, reading the telemetry, but outside the ACL's operators: the commands are
    // not reachable.
    let s = session(&viewer);
    let sub = s.declare_subscriber("teleop/rig1/state").wait().unwrap();
    assert!(!telemetry(&sub, |_, _| true).is_empty(), "the viewer reads the telemetry");
    assert_eq!(query(&s, "teleop/rig1/cmd/set", br#"{"name":"Gp","value":3}"#.to_vec()), None);
    let (out, _) = client(&rig, &viewer, &["set", "Gp", "3"]);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));

    // The operator, while teleoperating: accepted within 2 cycles, no jump of the target.
    let op = session(&operator);
    let pose = op.declare_subscriber("teleop/rig1/slave/pose").wait().unwrap();
    let state = op.declare_subscriber("teleop/rig1/state").wait().unwrap();
    let enabled = telemetry(&state, |_, v| v["state"] == "enabled");
    assert!(enabled.last().is_some_and(|(_, v)| v["state"] == "enabled"), "the rig teleoperates");
    let (out, reply) = client(&rig, &operator, &["set", "Gp", "2"]);
    assert_eq!(out.status.code(), Some(0), "{reply}\n{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(
        (reply["accepted"].clone(), reply["value"].clone(), reply["old"].clone()),
        (true.into(), 2.0.into(), 1.0.into())
    );
    let cycle = reply["cycle"].as_u64().expect("the cycle it took effect in");
    let samples = telemetry(&pose, |_, v| v["cycle"].as_u64().is_some_and(|c| c > cycle + 2));
    let at = |c: u64| samples.iter().find(|(_, v)| v["cycle"] == c).map(|(_, v)| v["x_des"].clone());
    let (before, after) = (at(cycle - 1).expect("the sample before"), at(cycle).expect("the sample of the change"));
    let jump = (0..3).map(|i| (after[i].as_f64().unwrap() - before[i].as_f64().unwrap()).abs()).fold(0.0, f64::max);
    assert!(jump < 1e-9, "the slave's target jumped {jump} m at cycle {cycle}");
    // Undrained, their queues would fill and hold up the session's replies.
    drop(pose);
    drop(state);

    // A whole fixture set, from the file a user edits: accepted with the count now in force;
    // the same set moved beyond the slave's reach: refused, the set in force unchanged.
    let walls = concat!(env!("CARGO_MANIFEST_DIR"), "/../teleop-core/data/walls/paper_cylinder.json");
    let (out, reply) = client(&rig, &operator, &["fixtures", walls]);
    assert_eq!(out.status.code(), Some(0), "{reply}\n{}", String::from_utf8_lossy(&out.stderr));
    let count = reply["value"]["count"].as_u64().expect("the fixtures in force");
    let written: Value = serde_json::from_str(&std::fs::read_to_string(walls).unwrap()).unwrap();
    assert_eq!(count as usize, written["walls"].as_array().unwrap().len(), "{reply}");
    let mut far = written.clone();
    far["walls"][0]["center"] = serde_json::json!([5.0, 0.0, 0.16]);
    let far_file = rig.dir.join("far.json");
    std::fs::write(&far_file, far.to_string()).unwrap();
    let (out, reply) = client(&rig, &operator, &["fixtures", far_file.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1), "{reply}");
    assert!(reply["why"].as_str().unwrap_or("").contains("beyond its reach"), "{reply}");
    let (_, reply) = client(&rig, &operator, &["fixtures", walls]);
    assert_eq!(reply["old"]["count"].as_u64(), Some(count), "the refused set changed nothing: {reply}");

    // Out of range and malformed: refused with a reason, nothing changed.
    for (args, why) in [
        (&["set", "Gp", "1000"][..], "outside its range"),
        (&["set", "Gp", "abc"], "`value` (a number)"),
        (&["set", "Kp", "1"], "not a parameter"),
    ] {
        let (out, reply) = client(&rig, &operator, args);
        assert_eq!(out.status.code(), Some(1), "{reply}");
        assert!(reply["why"].as_str().unwrap_or("").contains(why), "{args:?}: {reply}");
    }
    let mut seed = 0x2545F4914F6CDD1Du64;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    let verbs = ["set", "fixtures", "reset", "enable", "nonsense", "set/extra"];
    for _ in 0..1000 {
        let len = (next() % 64) as usize;
        let mut p: Vec<u8> = (0..len).map(|_| next() as u8).collect();
        if next() % 3 == 0 {
            p = format!(
                r#"{{"name":"Gp","value":{}}}"#,
                ["-1", "1e308", "null", "[]", "0", "\"2\""][(next() % 6) as usize]
            )
            .into_bytes();
        }
        let verb = verbs[(next() % verbs.len() as u64) as usize];
        let r = query(&op, &format!("teleop/rig1/cmd/{verb}"), p.clone())
            .unwrap_or_else(|| panic!("{verb} {} unanswered: {:?}", String::from_utf8_lossy(&p), rig.output()));
        assert_eq!(r["accepted"], false, "{verb}: {r}");
    }
    std::thread::sleep(Duration::from_millis(1100));
    let (_, reply) = client(&rig, &operator, &["set", "Gp", "2"]);
    assert_eq!((reply["accepted"].clone(), reply["old"].clone()), (true.into(), 2.0.into()), "{reply}");

    // The network stops the rig and cannot start it again.
    let (out, reply) = client(&rig, &operator, &["disable"]);
    assert_eq!(out.status.code(), Some(0), "{reply}");
    let r = query(&op, "teleop/rig1/cmd/enable", vec![]).unwrap();
    assert!(r["why"].as_str().unwrap().contains("cannot enable"), "{r}");
    std::thread::sleep(Duration::from_millis(500));
    let state = op.declare_subscriber("teleop/rig1/state").wait().unwrap();
    let states = telemetry(&state, |_, _| false);
    assert!(
        states.len() > 100 && states.iter().rev().take(100).all(|(_, v)| v["state"] == "disabled"),
        "{:?}",
        states.last()
    );
    drop(state);
    let (stdout, stderr) = rig.stop();
    assert!(
        stdout.contains("network commands on teleop/rig1/cmd/{set,fixtures,reset,disable} for operator"),
        "{stdout}"
    );
    assert!(stderr.contains("audit: user=operator set Gp 1.0 -> 2.0: accepted, in force from cycle"), "{stderr}");
    assert!(stderr.contains("REFUSED: Gp = 1000 is outside its range"), "{stderr}");
}

#[test]
fn without_access_control_a_listener_beyond_loopback_is_refused() {
    let out = Command::new(BIN)
        .args(["--duration", "1", "--listen", &format!("tcp/0.0.0.0:{}", free_port())])
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert_eq!(out.status.code(), Some(2), "{stdout}\n{stderr}");
    assert!(stderr.contains("beyond loopback") && stderr.contains("no access control configured"), "{stderr}");
}
