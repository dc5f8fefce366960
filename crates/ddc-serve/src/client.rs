//! A small blocking client of the API for the tests and `ddc bench serve`: HTTP/1.1 with
//! keep-alive over one TCP connection ([`HttpClient`]), and the WebSocket stream
//! ([`stream_frames`]). Bounded: every read and write has a timeout.

use std::io::{self, BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};

/// One answer.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct HttpResponse {
    /// Status code.
    pub status: u16,
    /// Headers, names lowercase.
    pub headers: Vec<(String, String)>,
    /// Body.
    pub body: Vec<u8>,
}

impl HttpResponse {
    /// The first header named `name` (lowercase).
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    }

    /// The body as JSON, or `None` when it is not.
    pub fn json(&self) -> Option<serde_json::Value> {
        serde_json::from_slice(&self.body).ok()
    }
}

/// A keep-alive HTTP/1.1 connection; reconnects when the server closed it.
pub struct HttpClient {
    addr: SocketAddr,
    timeout: Duration,
    conn: Option<BufReader<TcpStream>>,
}

fn invalid(msg: impl Into<String>) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidData, msg.into())
}

/// Largest body the client reads (the biggest answer is the mesh of a large character).
const MAX_BODY: usize = 256 << 20;

impl HttpClient {
    /// A client of `addr` whose reads and writes time out after `timeout`.
    pub fn new(addr: SocketAddr, timeout: Duration) -> HttpClient {
        HttpClient {
            addr,
            timeout,
            conn: None,
        }
    }

    fn connection(&mut self) -> io::Result<&mut BufReader<TcpStream>> {
        if self.conn.is_none() {
            let s = TcpStream::connect_timeout(&self.addr, self.timeout)?;
            s.set_read_timeout(Some(self.timeout))?;
            s.set_write_timeout(Some(self.timeout))?;
            s.set_nodelay(true)?;
            self.conn = Some(BufReader::new(s));
        }
        self.conn
            .as_mut()
            .ok_or_else(|| io::Error::other("no connection"))
    }

    /// `GET path`.
    pub fn get(&mut self, path: &str) -> io::Result<HttpResponse> {
        self.request("GET", path, &[], &[])
    }

    /// `POST path` with a JSON body.
    pub fn post_json(&mut self, path: &str, body: &[u8]) -> io::Result<HttpResponse> {
        self.request("POST", path, &[("content-type", "application/json")], body)
    }

    /// `POST path` with a JSON body, asking for the binary answer (`Accept:`
    /// [`crate::api::BINARY`]).
    pub fn post_json_for_binary(&mut self, path: &str, body: &[u8]) -> io::Result<HttpResponse> {
        self.request("POST", path, &[("accept", crate::api::BINARY)], body)
    }

    /// Sends one request and reads its answer. A connection the server had closed is
    /// reopened once.
    pub fn request(
        &mut self,
        method: &str,
        path: &str,
        headers: &[(&str, &str)],
        body: &[u8],
    ) -> io::Result<HttpResponse> {
        let mut head = format!(
            "{method} {path} HTTP/1.1\r\nhost: {}\r\ncontent-length: {}\r\n",
            self.addr,
            body.len()
        );
        for (n, v) in headers {
            head.push_str(&format!("{n}: {v}\r\n"));
        }
        head.push_str("\r\n");
        let fresh = self.conn.is_none();
        match self.exchange(head.as_bytes(), body) {
            Ok(r) => Ok(r),
            // A kept-alive connection the server closed in between: try once on a new one.
            Err(_) if !fresh => {
                self.conn = None;
                self.exchange(head.as_bytes(), body)
            }
            Err(e) => Err(e),
        }
    }

    fn exchange(&mut self, head: &[u8], body: &[u8]) -> io::Result<HttpResponse> {
        let result = self.exchange_once(head, body);
        match &result {
            Ok(r) if r.header("connection") == Some("close") => self.conn = None,
            Ok(_) => {}
            Err(_) => self.conn = None,
        }
        result
    }

    fn exchange_once(&mut self, head: &[u8], body: &[u8]) -> io::Result<HttpResponse> {
        let conn = self.connection()?;
        {
            let s = conn.get_mut();
            s.write_all(head)?;
            // The server may answer (413) and stop reading before the whole body is sent.
            if let Err(e) = s.write_all(body) {
                if e.kind() != io::ErrorKind::BrokenPipe
                    && e.kind() != io::ErrorKind::ConnectionReset
                {
                    return Err(e);
                }
            }
            s.flush()?;
        }
        read_response(conn)
    }
}

fn read_line(r: &mut impl BufRead) -> io::Result<String> {
    let mut line = String::new();
    let n = r.take(64 << 10).read_line(&mut line)?;
    if n == 0 {
        return Err(io::Error::new(
            io::ErrorKind::UnexpectedEof,
            "connection closed",
        ));
    }
    Ok(line.trim_end_matches(['\r', '\n']).to_string())
}

fn read_response(r: &mut impl BufRead) -> io::Result<HttpResponse> {
    let status_line = read_line(r)?;
    let status = status_line
        .split(' ')
        .nth(1)
        .and_then(|s| s.parse::<u16>().ok())
        .ok_or_else(|| invalid(format!("bad status line {status_line:?}")))?;
    let mut headers = Vec::new();
    loop {
        let line = read_line(r)?;
        if line.is_empty() {
            break;
        }
        if let Some((n, v)) = line.split_once(':') {
            headers.push((n.trim().to_ascii_lowercase(), v.trim().to_string()));
        }
        if headers.len() > 256 {
            return Err(invalid("too many headers"));
        }
    }
    let find = |name: &str| headers.iter().find(|(n, _)| n == name).map(|(_, v)| v);
    let chunked = find("transfer-encoding").is_some_and(|v| v.eq_ignore_ascii_case("chunked"));
    let body = if chunked {
        read_chunked(r)?
    } else {
        let len = match find("content-length") {
            Some(v) => v
                .parse::<usize>()
                .map_err(|_| invalid(format!("bad content-length {v:?}")))?,
            None => 0,
        };
        if len > MAX_BODY {
            return Err(invalid(format!("body of {len} bytes")));
        }
        let mut body = vec![0; len];
        r.read_exact(&mut body)?;
        body
    };
    Ok(HttpResponse {
        status,
        headers,
        body,
    })
}

fn read_chunked(r: &mut impl BufRead) -> io::Result<Vec<u8>> {
    let mut body = Vec::new();
    loop {
        let line = read_line(r)?;
        let size = usize::from_str_radix(line.split(';').next().unwrap_or("").trim(), 16)
            .map_err(|_| invalid(format!("bad chunk size {line:?}")))?;
        if size == 0 {
            // Trailers, then the blank line.
            while !read_line(r)?.is_empty() {}
            return Ok(body);
        }
        if body.len() + size > MAX_BODY {
            return Err(invalid("chunked body too large"));
        }
        let start = body.len();
        body.resize(start + size, 0);
        r.read_exact(&mut body[start..])?;
        read_line(r)?;
    }
}

/// Little-endian `f32`s of `bytes` (a binary pose answer or the tail of a stream frame).
pub fn f32s_le(bytes: &[u8]) -> Vec<f32> {
    bytes
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

/// What [`stream_frames`] received.
#[derive(Clone, Debug, PartialEq)]
pub struct StreamStats {
    /// Frame indices of the binary messages, in order.
    pub frames: Vec<u32>,
    /// Bytes of the largest message.
    pub message_bytes: usize,
    /// Seconds from the upgrade to the last message.
    pub seconds: f64,
    /// Positions of the first frame, `[N·3]`.
    pub first: Vec<f32>,
}

/// Opens `ws://addr{path_and_query}` and reads binary messages until the server closes or
/// `limit` messages arrived, each within `timeout`.
pub fn stream_frames(
    addr: SocketAddr,
    path_and_query: &str,
    limit: usize,
    timeout: Duration,
) -> io::Result<StreamStats> {
    let tcp = TcpStream::connect_timeout(&addr, timeout)?;
    tcp.set_read_timeout(Some(timeout))?;
    tcp.set_write_timeout(Some(timeout))?;
    tcp.set_nodelay(true)?;
    let url = format!("ws://{addr}{path_and_query}");
    let (mut ws, _) = tungstenite::client::client(url.as_str(), tcp)
        .map_err(|e| io::Error::other(e.to_string()))?;
    let t0 = Instant::now();
    let mut stats = StreamStats {
        frames: Vec::new(),
        message_bytes: 0,
        seconds: 0.0,
        first: Vec::new(),
    };
    while stats.frames.len() < limit {
        match ws.read() {
            Ok(tungstenite::Message::Binary(b)) => {
                if b.len() < 4 {
                    return Err(invalid("stream frame shorter than its index"));
                }
                stats
                    .frames
                    .push(u32::from_le_bytes([b[0], b[1], b[2], b[3]]));
                stats.message_bytes = stats.message_bytes.max(b.len());
                if stats.first.is_empty() {
                    stats.first = f32s_le(&b[4..]);
                }
                stats.seconds = t0.elapsed().as_secs_f64();
            }
            Ok(tungstenite::Message::Close(_)) => break,
            Ok(_) => {}
            Err(tungstenite::Error::ConnectionClosed | tungstenite::Error::AlreadyClosed) => break,
            Err(e) => return Err(io::Error::other(e.to_string())),
        }
    }
    let _ = ws.close(None);
    let _ = ws.flush();
    Ok(stats)
}
