//! `teleop-rt dashboard`'s server, without a browser (tests/python/test_rt_dashboard.py drives
//! Chromium against a running rig): the page and its assets come from the binary itself, and
//! the WebSocket sends JSON updates, which say so when no rig is heard.
#![cfg(feature = "telemetry")]

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

/// `teleop-rt dashboard` on a port of its own choosing, and that port (its first line).
fn dashboard(connect: &str, seconds: &str) -> (Child, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_teleop-rt"))
        .args(["dashboard", "--connect", connect, "--http", "127.0.0.1:0", "--duration", seconds])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .spawn()
        .expect("teleop-rt dashboard runs");
    let mut first = String::new();
    BufReader::new(child.stdout.as_mut().unwrap()).read_line(&mut first).unwrap();
    let addr = first.split("http://").nth(1).and_then(|s| s.split('/').next()).unwrap_or_else(|| panic!("{first}"));
    (child, addr.to_owned())
}

/// The status line, the headers and the body of `GET path`.
fn get(addr: &str, path: &str) -> (String, String, String) {
    let mut s = TcpStream::connect(addr).unwrap();
    write!(s, "GET {path} HTTP/1.1\r\nHost: {addr}\r\n\r\n").unwrap();
    let mut text = String::new();
    s.read_to_string(&mut text).unwrap();
    let (head, body) = text.split_once("\r\n\r\n").unwrap();
    let (status, headers) = head.split_once("\r\n").unwrap();
    (status.to_owned(), headers.to_owned(), body.to_owned())
}

#[test]
fn the_page_and_its_assets_are_served_from_the_binary() {
    let (mut child, addr) = dashboard(&format!("tcp/127.0.0.1:{}", free_port()), "5");
    let (status, headers, html) = get(&addr, "/");
    assert_eq!(status, "HTTP/1.1 200 OK");
    assert!(headers.contains("Content-Security-Policy: default-src 'self'"), "{headers}");
    assert!(html.contains("<title>teleop-rt dashboard</title>"), "{html}");
    for path in ["/page.js", "/page.css", "/model.json"] {
        let (status, _, body) = get(&addr, path);
        assert_eq!(status, "HTTP/1.1 200 OK", "{path}");
        assert!(html.contains(path) || path == "/model.json", "{path} is the page's");
        // No asset from elsewhere: the one absolute URL is SVG's namespace, a name, not fetched.
        let rest = body.replace("http://www.w3.org/2000/svg", "");
        if path != "/model.json" {
            assert!(!rest.contains("http://") && !rest.contains("https://"), "{path} refers to the network");
        }
    }
    assert!(!html.contains("http://") && !html.contains("https://"), "{html}");
    let (_, _, model) = get(&addr, "/model.json");
    let model: serde_json::Value = serde_json::from_str(&model).unwrap();
    assert!(model["master"].as_str().unwrap().contains("<robot name=\"master_arm\">"));
    assert!(model["slave"].as_str().unwrap().contains("<robot name=\"chula3\">"));
    assert_eq!(get(&addr, "/nothing").0, "HTTP/1.1 404 Not Found");
    assert_eq!(get(&addr, "/favicon.ico").0, "HTTP/1.1 204 No Content");
    child.kill().unwrap();
    child.wait().unwrap();
}

#[test]
fn the_websocket_sends_json_updates_that_say_no_rig_is_heard() {
    let (mut child, addr) = dashboard(&format!("tcp/127.0.0.1:{}", free_port()), "4");
    let (mut ws, _) = tungstenite::connect(format!("ws://{addr}/ws")).expect("the WebSocket opens");
    let start = Instant::now();
    let mut updates = Vec::new();
    while start.elapsed() < Duration::from_secs(3) {
        if let tungstenite::Message::Text(t) = ws.read().expect("an update") {
            updates.push(serde_json::from_str::<serde_json::Value>(&t).expect("JSON"));
        }
    }
    // Twenty a second.
    assert!(updates.len() >= 30, "{} updates in 3 s", updates.len());
    let last = updates.last().unwrap();
    assert_eq!(last["messages"], 0);
    let silence = last["silence"].as_str().unwrap_or_else(|| panic!("{last}"));
    assert!(silence.contains("no telemetry from teleop/*/** for"), "{silence}");
    assert!(last["latest"].as_object().unwrap().is_empty(), "{last}");
    // Without messages the exit status is 1, as `watch`'s.
    drop(ws);
    assert_eq!(child.wait().unwrap().code(), Some(1));
}
