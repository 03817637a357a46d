//! The dashboard's HTTP server: `GET /` the page, `/page.js`, `/page.css`, `/model.json` (the
//! arms' models), an empty `/favicon.ico`, and `/ws`, a WebSocket on which every update of the [`Hub`] goes out. One
//! thread per connection on std's blocking sockets (a dashboard has a handful of browsers);
//! each response closes its connection, the WebSocket lives until the browser or the server
//! goes.

use std::io::{ErrorKind, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use tungstenite::{Error as WsError, Message, Utf8Bytes};

/// What the server serves besides the WebSocket.
pub struct Assets {
    pub html: &'static str,
    pub js: &'static str,
    pub css: &'static str,
    /// `/model.json`.
    pub model: String,
}

/// Connections served at once; more are refused (503) rather than given a thread each.
const MAX_CONNECTIONS: usize = 32;

/// The longest request head read, bytes.
const MAX_HEAD: usize = 16 * 1024;

/// How long a client may take to send its request.
const REQUEST_TIMEOUT: Duration = Duration::from_secs(5);

/// Every resource of the page comes from this server: a reference to anything else is refused
/// by the browser (and shows in its console).
const CSP: &str = "default-src 'self'";

/// The latest update, numbered, for the WebSocket threads to pick up.
#[derive(Default)]
pub struct Hub {
    latest: Mutex<(u64, Utf8Bytes)>,
    changed: Condvar,
    stopped: AtomicBool,
}

impl Hub {
    /// Replaces the update (the previous one, if a client has not sent it yet, is skipped).
    pub fn publish(&self, text: String) {
        let mut l = self.latest.lock().unwrap_or_else(|e| e.into_inner());
        *l = (l.0 + 1, text.into());
        self.changed.notify_all();
    }

    /// An update newer than number `seen`, waiting up to `timeout` for one.
    fn newer(&self, seen: u64, timeout: Duration) -> Option<(u64, Utf8Bytes)> {
        let l = self.latest.lock().unwrap_or_else(|e| e.into_inner());
        let (l, _) = self.changed.wait_timeout_while(l, timeout, |l| l.0 == seen).unwrap_or_else(|e| e.into_inner());
        (l.0 != seen).then(|| l.clone())
    }

    fn stop(&self) {
        self.stopped.store(true, Ordering::Relaxed);
        self.changed.notify_all();
    }
}

/// A running server.
pub struct Server {
    /// Where it listens (the port chosen when 0 was asked for).
    pub addr: SocketAddr,
    hub: Arc<Hub>,
    clients: Arc<AtomicU64>,
    accept: JoinHandle<()>,
}

impl Server {
    /// Stops accepting, closes the WebSockets; returns how many were served.
    pub fn stop(self) -> u64 {
        self.hub.stop();
        let _ = self.accept.join();
        self.clients.load(Ordering::Relaxed)
    }
}

/// Listens on `addr` and serves `assets` and the updates of `hub`.
pub fn serve(addr: SocketAddr, assets: Assets, hub: Arc<Hub>) -> Result<Server, String> {
    let listener = TcpListener::bind(addr).map_err(|e| format!("dashboard: cannot listen on {addr}: {e}"))?;
    let addr = listener.local_addr().map_err(|e| format!("dashboard: {e}"))?;
    // Non-blocking accept, polled: the accept thread sees the stop.
    listener.set_nonblocking(true).map_err(|e| format!("dashboard: {e}"))?;
    let clients = Arc::new(AtomicU64::new(0));
    let (h, c) = (Arc::clone(&hub), Arc::clone(&clients));
    let accept = std::thread::Builder::new()
        .name("dashboard-http".into())
        .spawn(move || accept_loop(&listener, &Arc::new(assets), &h, &c))
        .map_err(|e| format!("dashboard: {e}"))?;
    Ok(Server { addr, hub, clients, accept })
}

fn accept_loop(listener: &TcpListener, assets: &Arc<Assets>, hub: &Arc<Hub>, clients: &Arc<AtomicU64>) {
    let open = Arc::new(AtomicUsize::new(0));
    while !hub.stopped.load(Ordering::Relaxed) {
        let stream = match listener.accept() {
            Ok((s, _)) => s,
            Err(e) if e.kind() == ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(20));
                continue;
            }
            Err(_) => continue,
        };
        if open.fetch_add(1, Ordering::Relaxed) >= MAX_CONNECTIONS {
            open.fetch_sub(1, Ordering::Relaxed);
            let _ = respond(stream, "503 Service Unavailable", "text/plain", b"too many connections\n");
            continue;
        }
        let (a, h, c, o) = (Arc::clone(assets), Arc::clone(hub), Arc::clone(clients), Arc::clone(&open));
        let spawned = std::thread::Builder::new().name("dashboard-client".into()).spawn(move || {
            // A client's failure (gone, garbled) ends its connection only.
            let _ = connection(stream, &a, &h, &c);
            o.fetch_sub(1, Ordering::Relaxed);
        });
        if spawned.is_err() {
            open.fetch_sub(1, Ordering::Relaxed);
        }
    }
}

/// One connection: a request answered, or a WebSocket served.
fn connection(stream: TcpStream, assets: &Assets, hub: &Hub, clients: &AtomicU64) -> std::io::Result<()> {
    // The accepted socket must block (it may inherit the listener's non-blocking mode).
    stream.set_nonblocking(false)?;
    stream.set_read_timeout(Some(REQUEST_TIMEOUT))?;
    let (method, path) = request_line(&stream)?;
    if method == "GET" && path == "/ws" {
        clients.fetch_add(1, Ordering::Relaxed);
        return websocket(stream, hub);
    }
    read_head(&stream)?;
    if method != "GET" {
        return respond(stream, "405 Method Not Allowed", "text/plain", b"GET only\n");
    }
    let (kind, body) = match path.as_str() {
        "/" | "/index.html" => ("text/html; charset=utf-8", assets.html.as_bytes()),
        "/page.js" => ("text/javascript; charset=utf-8", assets.js.as_bytes()),
        "/page.css" => ("text/css; charset=utf-8", assets.css.as_bytes()),
        "/model.json" => ("application/json", assets.model.as_bytes()),
        // What browsers ask for unprompted: nothing, rather than an error in their console.
        "/favicon.ico" => return respond(stream, "204 No Content", "image/x-icon", b""),
        _ => return respond(stream, "404 Not Found", "text/plain", b"not found\n"),
    };
    respond(stream, "200 OK", kind, body)
}

/// The method and path of the request, looked at without taking them from the socket (the
/// WebSocket handshake reads the whole request itself).
fn request_line(stream: &TcpStream) -> std::io::Result<(String, String)> {
    let deadline = Instant::now() + REQUEST_TIMEOUT;
    let mut buf = [0u8; 2048];
    loop {
        let n = stream.peek(&mut buf)?;
        if n == 0 {
            return Err(ErrorKind::UnexpectedEof.into());
        }
        if let Some(end) = buf[..n].windows(2).position(|w| w == b"\r\n") {
            let line = String::from_utf8_lossy(&buf[..end]);
            let mut parts = line.split(' ');
            let (method, target) = (parts.next().unwrap_or(""), parts.next().unwrap_or(""));
            // The query, if any, is not part of the path.
            let path = target.split('?').next().unwrap_or("");
            return Ok((method.to_owned(), path.to_owned()));
        }
        if n == buf.len() || Instant::now() > deadline {
            return Err(ErrorKind::InvalidData.into());
        }
        // Only part of the line yet: peek returns at once while it is there.
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Reads the request head up to its blank line (a GET has no body).
fn read_head(mut stream: &TcpStream) -> std::io::Result<()> {
    let mut head = Vec::new();
    let mut buf = [0u8; 1024];
    while !head.ends_with(b"\r\n\r\n") {
        let n = stream.read(&mut buf)?;
        if n == 0 {
            break;
        }
        head.extend_from_slice(&buf[..n]);
        if head.len() > MAX_HEAD {
            return Err(ErrorKind::InvalidData.into());
        }
    }
    Ok(())
}

fn respond(mut stream: TcpStream, status: &str, kind: &str, body: &[u8]) -> std::io::Result<()> {
    let head = format!(
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nCache-Control: no-store\r\n\
         Content-Security-Policy: {CSP}\r\nX-Content-Type-Options: nosniff\r\nConnection: close\r\n\r\n",
        body.len()
    );
    stream.write_all(head.as_bytes())?;
    stream.write_all(body)?;
    stream.flush()
}

/// Sends each new update of `hub` until the browser closes or the server stops.
fn websocket(stream: TcpStream, hub: &Hub) -> std::io::Result<()> {
    let mut ws = tungstenite::accept(stream).map_err(|e| std::io::Error::other(e.to_string()))?;
    // Reads only to answer pings and the close: a short wait, then back to sending.
    ws.get_ref().set_read_timeout(Some(Duration::from_millis(1)))?;
    let io = |e: WsError| std::io::Error::other(e.to_string());
    let mut seen = 0;
    loop {
        if hub.stopped.load(Ordering::Relaxed) {
            let _ = ws.close(None);
            let _ = ws.flush();
            return Ok(());
        }
        if let Some((n, text)) = hub.newer(seen, Duration::from_millis(200)) {
            seen = n;
            ws.send(Message::Text(text)).map_err(io)?;
        }
        match ws.read() {
            Ok(_) => {}
            Err(WsError::Io(e)) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
            Err(WsError::ConnectionClosed | WsError::AlreadyClosed) => return Ok(()),
            Err(e) => return Err(io(e)),
        }
    }
}
