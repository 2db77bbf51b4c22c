//! A stand-in for a chat-completions server and a RAM service: a plain-`std` HTTP/1.1 server on
//! a loopback port (a thread per connection) that answers every query validly, optionally after
//! a delay, and counts what it saw.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use serde_json::{Value, json};

/// What the stand-in saw.
#[derive(Default)]
pub(crate) struct Seen {
    /// Milliseconds every answer waits (0: at once).
    pub delay_ms: AtomicU64,
    pub chat: AtomicUsize,
    pub tag: AtomicUsize,
    pub authorization: Mutex<Vec<String>>,
}

/// A valid answer to a chat-completions request, chosen by its schema name.
fn chat_answer(body: &Value) -> Value {
    let name = body.pointer("/response_format/json_schema/name").and_then(Value::as_str);
    let content = match name {
        Some("arrow_choice") => json!({"rationale": "open floor", "action": 1}),
        Some("target_verification") => json!({"rationale": "unsure", "verified": false}),
        Some("corrected_direction") => json!({"rationale": "new area", "direction": 90}),
        _ => json!({"description": "a hall with a door", "rationale": "the door",
                    "target_visible": false, "direction": 30}),
    };
    json!({
        "id": "chatcmpl-1", "object": "chat.completion", "created": 1, "model": "stand-in",
        "choices": [{"index": 0, "logprobs": null, "finish_reason": "stop",
            "message": {"role": "assistant", "content": content.to_string(), "refusal": null}}],
        "usage": {"prompt_tokens": 700, "completion_tokens": 30, "total_tokens": 730},
    })
}

fn serve(mut stream: TcpStream, seen: &Seen) {
    let _ = stream.set_nodelay(true);
    let mut reader = BufReader::new(stream.try_clone().unwrap());
    loop {
        let mut request_line = String::new();
        if reader.read_line(&mut request_line).unwrap_or(0) == 0 {
            return;
        }
        let path = request_line.split_whitespace().nth(1).unwrap_or("").to_owned();
        let mut length = 0usize;
        loop {
            let mut header = String::new();
            if reader.read_line(&mut header).unwrap_or(0) == 0 {
                return;
            }
            let header = header.trim_end();
            if header.is_empty() {
                break;
            }
            let (name, value) = header.split_once(':').unwrap_or((header, ""));
            match name.to_ascii_lowercase().as_str() {
                "content-length" => length = value.trim().parse().unwrap_or(0),
                "authorization" => seen.authorization.lock().unwrap().push(value.trim().into()),
                _ => {}
            }
        }
        let mut body = vec![0; length];
        if reader.read_exact(&mut body).is_err() {
            return;
        }
        let body: Value = serde_json::from_slice(&body).unwrap_or(Value::Null);
        let delay = seen.delay_ms.load(Ordering::SeqCst);
        if delay > 0 {
            std::thread::sleep(std::time::Duration::from_millis(delay));
        }
        let reply = if path.ends_with("/chat/completions") {
            seen.chat.fetch_add(1, Ordering::SeqCst);
            chat_answer(&body)
        } else if path.ends_with("/tag") {
            seen.tag.fetch_add(1, Ordering::SeqCst);
            json!({"tags": ["couch", "lamp", "door"], "scores": {"couch": 0.9}})
        } else {
            json!({"error": {"message": "not found"}})
        };
        let text = reply.to_string();
        // One write: a head and a body written apart would wait for the client's delayed ACK
        // (Nagle's algorithm), 40 ms an answer.
        let answer = format!(
            "HTTP/1.1 200 OK\r\ncontent-type: application/json\r\ncontent-length: {}\r\n\r\n{text}",
            text.len()
        );
        if stream.write_all(answer.as_bytes()).is_err() {
            return;
        }
    }
}

/// Serves the stand-in on `listener` (a thread per connection); returns what it sees.
pub(crate) fn serve_on(listener: TcpListener) -> Arc<Seen> {
    let seen = Arc::new(Seen::default());
    let s = Arc::clone(&seen);
    std::thread::spawn(move || {
        for stream in listener.incoming().flatten() {
            let s = Arc::clone(&s);
            std::thread::spawn(move || serve(stream, &s));
        }
    });
    seen
}

/// Starts the stand-in on a free port; returns its base URL and what it saw.
pub(crate) fn stand_in() -> (String, Arc<Seen>) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let url = format!("http://{}", listener.local_addr().unwrap());
    (url, serve_on(listener))
}
