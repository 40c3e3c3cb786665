//! canopy-testkit: helpers shared by canopy's test suites (never shipped).
//!
//! [`ChatServer`] is an OpenAI-compatible Chat Completions server on
//! loopback, written on `std::net::TcpListener` so a test can script not
//! only replies but transport faults (a delay, a connection closed in the
//! middle of a response). It speaks real HTTP/1.1 and the real JSON shapes
//! (`POST /v1/chat/completions`, `choices[0].message.content`), records
//! every request, and answers from a script or from a handler closure.
//!
//! [`oracle`] answers canopy's decision prompts by the stated rules (a
//! stand-in for a well-behaved model) for whole-mission tests.
//!
//! ```no_run
//! use canopy_testkit::{ChatServer, Reply};
//! let server = ChatServer::scripted(vec![Reply::content("2|||5")]);
//! let base = server.base_url(); // http://127.0.0.1:PORT/v1
//! # let _ = base;
//! ```

use serde_json::{json, Value};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

/// The path the server answers; anything else gets a 404.
pub const CHAT_PATH: &str = "/v1/chat/completions";

/// Requests larger than this are refused (a test server, not a product).
const MAX_BODY: usize = 8 * 1024 * 1024;

/// One scripted answer.
#[derive(Clone, Debug)]
pub enum Reply {
    /// 200 with a `chat.completion` whose `choices[0].message.content` is this.
    Content(String),
    /// 200 with a `chat.completion` whose `choices` is empty.
    EmptyChoices,
    /// An HTTP error status with an OpenAI-style error body.
    Status(u16),
    /// 429 with a `Retry-After` header (its raw value, e.g. `"1"`).
    RateLimited { retry_after: String },
    /// Any status, extra headers and raw body.
    Raw {
        status: u16,
        headers: Vec<(String, String)>,
        body: String,
    },
    /// Waits, then answers with the inner reply.
    Delayed(Duration, Box<Reply>),
    /// Sends the status line, headers (announcing a longer body) and half a
    /// body, then closes the connection.
    CloseMidResponse,
    /// Reads the request, then closes without a byte of response.
    CloseWithoutResponse,
}

impl Reply {
    /// Shorthand for [`Reply::Content`].
    pub fn content(s: impl Into<String>) -> Reply {
        Reply::Content(s.into())
    }

    /// Shorthand for [`Reply::Delayed`].
    pub fn delayed(d: Duration, inner: Reply) -> Reply {
        Reply::Delayed(d, Box::new(inner))
    }
}

/// A request as the server received it.
#[derive(Clone, Debug)]
pub struct RecordedRequest {
    pub method: String,
    /// The request target without its query string.
    pub path: String,
    /// The query string (without `?`), if the target had one.
    pub query: Option<String>,
    /// Header names lower-cased, in arrival order.
    pub headers: Vec<(String, String)>,
    pub body: String,
}

impl RecordedRequest {
    /// First header with this (case-insensitive) name.
    pub fn header(&self, name: &str) -> Option<&str> {
        let name = name.to_ascii_lowercase();
        self.headers
            .iter()
            .find(|(k, _)| *k == name)
            .map(|(_, v)| v.as_str())
    }

    /// The body as JSON, if it is JSON.
    pub fn json(&self) -> Option<Value> {
        serde_json::from_str(&self.body).ok()
    }

    /// The content of the first message with this role.
    pub fn message(&self, role: &str) -> Option<String> {
        let v = self.json()?;
        v.get("messages")?
            .as_array()?
            .iter()
            .find(|m| m.get("role").and_then(Value::as_str) == Some(role))?
            .get("content")?
            .as_str()
            .map(str::to_owned)
    }
}

type Handler = dyn Fn(&RecordedRequest, usize) -> Reply + Send + Sync;

/// An OpenAI-compatible chat server on `127.0.0.1`, for one test. Dropping
/// it stops accepting connections.
pub struct ChatServer {
    addr: SocketAddr,
    requests: Arc<Mutex<Vec<RecordedRequest>>>,
    stop: Arc<AtomicBool>,
    accept: Option<JoinHandle<()>>,
}

impl ChatServer {
    /// Answers the n-th request with `replies[n]`; once the script is used
    /// up, repeats its last reply (an empty script answers 500).
    pub fn scripted(replies: Vec<Reply>) -> ChatServer {
        ChatServer::with_handler(move |_, n| {
            replies
                .get(n)
                .or(replies.last())
                .cloned()
                .unwrap_or(Reply::Status(500))
        })
    }

    /// Answers each request with `handler(request, index)`; the index counts
    /// chat requests from 0.
    pub fn with_handler(
        handler: impl Fn(&RecordedRequest, usize) -> Reply + Send + Sync + 'static,
    ) -> ChatServer {
        // Binding loopback port 0 only fails when the machine has no
        // loopback at all; a test cannot run then.
        let listener = TcpListener::bind("127.0.0.1:0").expect("bind 127.0.0.1:0");
        let addr = listener.local_addr().expect("local_addr");
        let requests = Arc::new(Mutex::new(Vec::new()));
        let stop = Arc::new(AtomicBool::new(false));
        let handler: Arc<Handler> = Arc::new(handler);
        let counter = Arc::new(AtomicUsize::new(0));
        let accept = {
            let requests = requests.clone();
            let stop = stop.clone();
            std::thread::spawn(move || {
                for conn in listener.incoming() {
                    if stop.load(Ordering::SeqCst) {
                        break;
                    }
                    let Ok(stream) = conn else { continue };
                    let requests = requests.clone();
                    let handler = handler.clone();
                    let counter = counter.clone();
                    // One thread per connection, so a delayed reply does
                    // not hold up a retry on a fresh connection.
                    std::thread::spawn(move || {
                        serve(stream, &requests, &*handler, &counter);
                    });
                }
            })
        };
        ChatServer {
            addr,
            requests,
            stop,
            accept: Some(accept),
        }
    }

    /// The base URL a client appends `/chat/completions` to.
    pub fn base_url(&self) -> String {
        format!("http://{}/v1", self.addr)
    }

    /// The socket address.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Every chat request received so far.
    pub fn requests(&self) -> Vec<RecordedRequest> {
        self.requests.lock().map(|r| r.clone()).unwrap_or_default()
    }

    /// How many chat requests arrived.
    pub fn request_count(&self) -> usize {
        self.requests.lock().map(|r| r.len()).unwrap_or(0)
    }
}

impl Drop for ChatServer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        // Wake the blocking accept.
        let _ = TcpStream::connect_timeout(&self.addr, Duration::from_millis(200));
        if let Some(h) = self.accept.take() {
            let _ = h.join();
        }
    }
}

/// A loopback URL nothing listens on (connection refused).
pub fn refused_base_url() -> String {
    let listener = TcpListener::bind("127.0.0.1:0").expect("bind 127.0.0.1:0");
    let addr = listener.local_addr().expect("local_addr");
    drop(listener);
    format!("http://{addr}/v1")
}

/// The JSON body of a successful `chat.completion`.
pub fn completion_body(model: &str, content: &str) -> Value {
    json!({
        "id": "chatcmpl-canopy-test",
        "object": "chat.completion",
        "created": 0,
        "model": model,
        "choices": [{
            "index": 0,
            "message": { "role": "assistant", "content": content },
            "logprobs": null,
            "finish_reason": "stop"
        }],
        "usage": { "prompt_tokens": 0, "completion_tokens": 0, "total_tokens": 0 }
    })
}

fn serve(
    stream: TcpStream,
    requests: &Mutex<Vec<RecordedRequest>>,
    handler: &Handler,
    counter: &AtomicUsize,
) {
    let _ = stream.set_read_timeout(Some(Duration::from_secs(10)));
    let Ok(write_half) = stream.try_clone() else {
        return;
    };
    let mut reader = BufReader::new(stream);
    let Some(req) = read_request(&mut reader) else {
        return;
    };
    let mut out = write_half;
    if req.method != "POST" || req.path != CHAT_PATH {
        let body = error_body(404, "not found");
        let _ = write_response(&mut out, 404, &[], &body);
        return;
    }
    if let Ok(mut r) = requests.lock() {
        r.push(req.clone());
    }
    let n = counter.fetch_add(1, Ordering::SeqCst);
    let reply = handler(&req, n);
    let model = req
        .json()
        .and_then(|v| v.get("model").and_then(Value::as_str).map(str::to_owned))
        .unwrap_or_default();
    answer(&mut out, reply, &model);
}

fn answer(out: &mut TcpStream, reply: Reply, model: &str) {
    match reply {
        Reply::Content(c) => {
            let body = completion_body(model, &c).to_string();
            let _ = write_response(out, 200, &[], &body);
        }
        Reply::EmptyChoices => {
            let mut v = completion_body(model, "");
            v["choices"] = json!([]);
            let _ = write_response(out, 200, &[], &v.to_string());
        }
        Reply::Status(s) => {
            let _ = write_response(out, s, &[], &error_body(s, "scripted error"));
        }
        Reply::RateLimited { retry_after } => {
            let h = [("Retry-After".to_owned(), retry_after)];
            let _ = write_response(out, 429, &h, &error_body(429, "rate limited"));
        }
        Reply::Raw {
            status,
            headers,
            body,
        } => {
            let _ = write_response(out, status, &headers, &body);
        }
        Reply::Delayed(d, inner) => {
            std::thread::sleep(d);
            answer(out, *inner, model);
        }
        Reply::CloseMidResponse => {
            let body = completion_body(model, "2|||5").to_string();
            let half = &body.as_bytes()[..body.len() / 2];
            let head = format!(
                "HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
                body.len()
            );
            let _ = out.write_all(head.as_bytes());
            let _ = out.write_all(half);
            let _ = out.flush();
            let _ = out.shutdown(std::net::Shutdown::Both);
        }
        Reply::CloseWithoutResponse => {
            let _ = out.shutdown(std::net::Shutdown::Both);
        }
    }
}

fn error_body(status: u16, msg: &str) -> String {
    json!({ "error": { "message": msg, "type": "server_error", "code": status } }).to_string()
}

fn reason(status: u16) -> &'static str {
    match status {
        200 => "OK",
        400 => "Bad Request",
        401 => "Unauthorized",
        404 => "Not Found",
        429 => "Too Many Requests",
        500 => "Internal Server Error",
        502 => "Bad Gateway",
        503 => "Service Unavailable",
        _ => "Status",
    }
}

fn write_response(
    out: &mut TcpStream,
    status: u16,
    headers: &[(String, String)],
    body: &str,
) -> std::io::Result<()> {
    let mut head = format!(
        "HTTP/1.1 {status} {}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n",
        reason(status),
        body.len()
    );
    for (k, v) in headers {
        head.push_str(&format!("{k}: {v}\r\n"));
    }
    head.push_str("\r\n");
    out.write_all(head.as_bytes())?;
    out.write_all(body.as_bytes())?;
    out.flush()
}

fn read_request(reader: &mut BufReader<TcpStream>) -> Option<RecordedRequest> {
    let mut line = String::new();
    reader.read_line(&mut line).ok()?;
    let mut parts = line.split_whitespace();
    let method = parts.next()?.to_owned();
    let target = parts.next()?;
    let (path, query) = match target.split_once('?') {
        Some((p, q)) => (p.to_owned(), Some(q.to_owned())),
        None => (target.to_owned(), None),
    };
    let mut headers = Vec::new();
    loop {
        let mut h = String::new();
        if reader.read_line(&mut h).ok()? == 0 {
            return None;
        }
        let h = h.trim_end_matches(['\r', '\n']);
        if h.is_empty() {
            break;
        }
        if let Some((k, v)) = h.split_once(':') {
            headers.push((k.trim().to_ascii_lowercase(), v.trim().to_owned()));
        }
    }
    let len = headers
        .iter()
        .find(|(k, _)| k == "content-length")
        .and_then(|(_, v)| v.parse::<usize>().ok())
        .unwrap_or(0);
    if len > MAX_BODY {
        return None;
    }
    let mut body = vec![0u8; len];
    reader.read_exact(&mut body).ok()?;
    Some(RecordedRequest {
        method,
        path,
        query,
        headers,
        body: String::from_utf8_lossy(&body).into_owned(),
    })
}
pub mod oracle;
