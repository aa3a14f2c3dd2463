//! The viewer's HTTP server: loopback only, a few worker threads over one
//! `tiny_http` listener, and the routes of `docs/viewer.md`.
//!
//! Refused: a `Host` header other than `127.0.0.1:PORT` or `localhost:PORT`
//! (a page of another site reaching the server through DNS rebinding), and
//! any file path that is absolute, has a `..`, `.` or empty component, or
//! resolves (through symlinks) outside the served directory.

use std::fs;
use std::io::Write;
use std::net::{Ipv4Addr, SocketAddr, TcpListener};
use std::path::{Component, Path, PathBuf};
use std::sync::Arc;

use percent_encoding::percent_decode_str;
use socket2::{Domain, Protocol, Socket, Type};
use tiny_http::{Header, Method, Request, Response, Server};

use super::assets;
use super::Source;

/// Requests served at once: the page fetches frames and fields while a
/// live `step` waits for the simulation.
const WORKERS: usize = 4;

struct Reply {
    status: u16,
    content_type: &'static str,
    body: Vec<u8>,
}

impl Reply {
    fn ok(content_type: &'static str, body: Vec<u8>) -> Self {
        Self {
            status: 200,
            content_type,
            body,
        }
    }

    fn json(value: &serde_json::Value) -> Self {
        Self::ok("application/json", value.to_string().into_bytes())
    }

    fn error(status: u16, message: impl Into<String>) -> Self {
        Self {
            status,
            content_type: "text/plain; charset=utf-8",
            body: message.into().into_bytes(),
        }
    }
}

/// Binds 127.0.0.1:`port` (0: a free port), prints the address to `out`,
/// and serves `source` until the process ends.
pub fn serve(source: Arc<dyn Source>, port: u16, out: &mut dyn Write) -> Result<(), String> {
    let server = Server::from_listener(listener(port)?, None)
        .map_err(|e| format!("serving 127.0.0.1:{port}: {e}"))?;
    let port = server
        .server_addr()
        .to_ip()
        .ok_or("the server has no IP address")?
        .port();
    writeln!(out, "viewer: http://127.0.0.1:{port}/ (Ctrl-C stops it)")
        .and_then(|()| out.flush())
        .map_err(|e| e.to_string())?;
    let server = Arc::new(server);
    let workers: Vec<_> = (0..WORKERS)
        .map(|_| {
            let (server, source) = (server.clone(), source.clone());
            std::thread::spawn(move || {
                while let Ok(request) = server.recv() {
                    respond(request, &*source, port);
                }
            })
        })
        .collect();
    for w in workers {
        w.join().map_err(|_| "a server thread panicked")?;
    }
    Ok(())
}

/// A TCP listener on 127.0.0.1:`port` with TCP_NODELAY, which the
/// accepted connections inherit: without it, a reply's last segment waits
/// for the browser's delayed ACK of the one before (40 ms stalls measured
/// on kept-alive connections, `docs/viewer.md`).
fn listener(port: u16) -> Result<TcpListener, String> {
    let fail = |e: std::io::Error| format!("binding 127.0.0.1:{port}: {e}");
    let socket = Socket::new(Domain::IPV4, Type::STREAM, Some(Protocol::TCP)).map_err(fail)?;
    socket.set_tcp_nodelay(true).map_err(fail)?;
    // As std binds on Unix: a restarted viewer may take its port back at once.
    #[cfg(unix)]
    socket.set_reuse_address(true).map_err(fail)?;
    socket
        .bind(&SocketAddr::from((Ipv4Addr::LOCALHOST, port)).into())
        .map_err(fail)?;
    socket.listen(128).map_err(fail)?;
    Ok(socket.into())
}

fn respond(mut request: Request, source: &dyn Source, port: u16) {
    let mut body = Vec::new();
    let reply = match request.as_reader().read_to_end(&mut body) {
        Ok(_) => route(&request, &body, source, port),
        Err(e) => Reply::error(400, format!("reading the request: {e}")),
    };
    let header =
        |k: &str, v: &str| Header::from_bytes(k.as_bytes(), v.as_bytes()).expect("ASCII header");
    // With its length known, one body: tiny_http would send replies from
    // 32 KiB on in chunks, which Chromium took 12x longer to read (96 ms
    // for a 110 KB frame, `docs/viewer.md`).
    let response = Response::from_data(reply.body)
        .with_chunked_threshold(usize::MAX)
        .with_status_code(reply.status)
        .with_header(header("Content-Type", reply.content_type))
        .with_header(header("Cache-Control", "no-store"))
        .with_header(header("X-Content-Type-Options", "nosniff"));
    // A page that went away mid-reply is no error of the server's.
    let _ = request.respond(response);
}

fn route(request: &Request, body: &[u8], source: &dyn Source, port: u16) -> Reply {
    let host = request
        .headers()
        .iter()
        .find(|h| h.field.equiv("Host"))
        .map(|h| h.value.as_str().to_string());
    let allowed = [format!("127.0.0.1:{port}"), format!("localhost:{port}")];
    if !host.as_ref().is_some_and(|h| allowed.contains(h)) {
        return Reply::error(
            403,
            format!("Host {host:?} refused: the viewer answers only 127.0.0.1:{port}"),
        );
    }
    let url = request.url();
    let path = url.split(['?', '#']).next().unwrap_or("");
    let result = match (request.method(), path) {
        (Method::Get, "/api/scene") => Ok(Reply::json(&source.scene())),
        (Method::Get, "/api/status") => source.status().map(|s| Reply::json(&s)),
        (Method::Get, "/api/stats") => source
            .stats()
            .map(|s| Reply::ok("text/csv; charset=utf-8", s.into_bytes())),
        (Method::Get, p) if p.starts_with("/api/frame/") => {
            index(&p["/api/frame/".len()..]).and_then(|k| source.frame(k).map(binary))
        }
        (Method::Get, p) if p.starts_with("/api/field/") => {
            let rest = &p["/api/field/".len()..];
            match rest.split_once('/') {
                Some((k, name)) => index(k).and_then(|k| match source.field(k, name) {
                    Ok(Some(bytes)) => Ok(binary(bytes)),
                    Ok(None) => Ok(Reply::error(404, format!("no field '{name}'"))),
                    Err(e) => Err(e),
                }),
                None => Ok(Reply::error(404, "a field is /api/field/FRAME/NAME")),
            }
        }
        (Method::Get, p) if p.starts_with("/api/range/") => {
            let name = &p["/api/range/".len()..];
            source.range(name).map(|r| match r {
                Some(range) => Reply::json(&serde_json::json!(range)),
                None => Reply::error(404, format!("no field '{name}'")),
            })
        }
        (Method::Get, p) if p.starts_with("/api/contacts/") => index(&p["/api/contacts/".len()..])
            .and_then(|k| source.contacts(k).map(|c| Reply::json(&c))),
        (Method::Post, p) if p.starts_with("/api/live/") => source
            .control(&p["/api/live/".len()..], body)
            .map(|s| Reply::json(&s)),
        (Method::Get, p) if p.starts_with("/files/") => Ok(match source.files() {
            Some(dir) => file(dir, &p["/files/".len()..]),
            None => Reply::error(404, "a live scene has no output directory"),
        }),
        (Method::Get, p) => Ok(match assets::find(p) {
            Some((content_type, bytes)) => Reply::ok(content_type, bytes.to_vec()),
            None => Reply::error(404, format!("no page {p}")),
        }),
        (method, p) => Ok(Reply::error(405, format!("{method} {p}: not served"))),
    };
    result.unwrap_or_else(|e| Reply::error(400, e))
}

fn binary(bytes: Vec<u8>) -> Reply {
    Reply::ok("application/octet-stream", bytes)
}

fn index(text: &str) -> Result<usize, String> {
    text.parse()
        .map_err(|_| format!("'{text}' is not a frame index"))
}

/// The file `rel` (percent-encoded, relative) of `dir`.
fn file(dir: &Path, rel: &str) -> Reply {
    match resolve(dir, rel) {
        Ok(path) => match fs::read(&path) {
            Ok(bytes) => {
                let text = ["csv", "json", "pvd", "svg", "txt"]
                    .iter()
                    .any(|e| path.extension().is_some_and(|x| x == *e));
                let content_type = match path.extension().and_then(|x| x.to_str()) {
                    Some("png") => "image/png",
                    Some("gif") => "image/gif",
                    Some("svg") => "image/svg+xml",
                    _ if text => "text/plain; charset=utf-8",
                    _ => "application/octet-stream",
                };
                Reply::ok(content_type, bytes)
            }
            Err(e) => Reply::error(404, format!("{rel}: {e}")),
        },
        Err(reply) => reply,
    }
}

/// The path of `rel` inside `dir`, or the refusal (module doc).
fn resolve(dir: &Path, rel: &str) -> Result<PathBuf, Reply> {
    let refused = |why: &str| Reply::error(403, format!("{rel}: refused ({why})"));
    let decoded = percent_decode_str(rel)
        .decode_utf8()
        .map_err(|_| refused("not UTF-8"))?;
    if decoded.contains(['\0', '\\']) {
        return Err(refused("a NUL or backslash"));
    }
    let path = Path::new(decoded.as_ref());
    if path.is_absolute() || decoded.starts_with('/') {
        return Err(refused("an absolute path"));
    }
    if decoded
        .split('/')
        .any(|c| c.is_empty() || c == "." || c == "..")
        || path
            .components()
            .any(|c| !matches!(c, Component::Normal(_)))
    {
        return Err(refused("a '..', '.' or empty component"));
    }
    let root = dir
        .canonicalize()
        .map_err(|e| Reply::error(500, format!("{}: {e}", dir.display())))?;
    let full = root
        .join(path)
        .canonicalize()
        .map_err(|e| Reply::error(404, format!("{rel}: {e}")))?;
    if !full.starts_with(&root) {
        return Err(refused("outside the served directory"));
    }
    if !full.is_file() {
        return Err(Reply::error(404, format!("{rel}: not a file")));
    }
    Ok(full)
}
