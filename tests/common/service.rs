//! Driving `rememnav serve` from a test or benchmark: the binary on a free loopback port and a
//! plain-`std` HTTP/1.1 client (one connection per request).

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use std::sync::{Arc, OnceLock};

use base64::Engine;
use rememnav_geometry::Observation;
use rememnav_sim::{Episode, GoalObject, SceneRuntime, SimConfig, builtin};
use serde_json::{Value, json};

/// What checks every answer the client gets (`method`, `path`, status, content type, body): the
/// serve suite installs its `OpenAPI` check (`contract.rs`); unset elsewhere.
pub(crate) static ANSWER_CHECK: OnceLock<AnswerCheck> = OnceLock::new();

/// A check of one answer: `method`, `path`, status, content type, body.
pub(crate) type AnswerCheck = fn(&str, &str, u16, &str, &[u8]);

/// A running `rememnav serve`; killed when dropped.
pub(crate) struct Server {
    pub child: Child,
    pub addr: String,
}

impl Server {
    /// Starts `rememnav serve` with `args` on a free port.
    pub(crate) fn start(args: &[&str], env: &[(&str, &str)]) -> Self {
        let mut command = super::rememnav();
        command.args(["-q", "serve", "--addr", "127.0.0.1:0"]).args(args);
        for (k, v) in env {
            command.env(k, v);
        }
        Self::spawn(command)
    }

    /// Starts `rememnav serve` with `args` on a free port, allowed at most `max_fds` open file
    /// descriptors (`ulimit -n`, through `sh`, which then becomes the service).
    pub(crate) fn start_with_fd_limit(max_fds: u32, args: &[&str]) -> Self {
        let mut command = Command::new("sh");
        command
            .arg("-c")
            .arg(format!("ulimit -n {max_fds} && exec \"$0\" \"$@\""))
            .arg(super::REMEMNAV)
            .args(["-q", "serve", "--addr", "127.0.0.1:0"])
            .args(args);
        Self::spawn(command)
    }

    fn spawn(mut command: Command) -> Self {
        let mut child = command.stdout(Stdio::piped()).stderr(Stdio::inherit()).spawn().unwrap();
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
        let addr = line.trim().strip_prefix("listening on http://").unwrap_or_else(|| {
            panic!("unexpected first line {line:?}");
        });
        Self { addr: addr.to_owned(), child }
    }

    /// A new connection to the service, with a read timeout of `read_timeout`.
    pub(crate) fn connect(&self, read_timeout: Duration) -> TcpStream {
        let stream = TcpStream::connect(&self.addr).unwrap();
        stream.set_read_timeout(Some(read_timeout)).unwrap();
        stream
    }

    /// The `/metrics` text (with `token`, when the service needs one).
    pub(crate) fn metrics(&self, token: Option<&str>) -> String {
        let (status, text) = self.raw("GET", "/metrics", b"", token);
        assert_eq!(status, 200);
        String::from_utf8(text).unwrap()
    }

    /// `method path` with a JSON body (or none) → status and body (JSON when it parses).
    pub(crate) fn call(
        &self,
        method: &str,
        path: &str,
        body: Option<&Value>,
        token: Option<&str>,
    ) -> (u16, Value) {
        let body = body.map(Value::to_string).unwrap_or_default();
        let (status, text) = self.raw(method, path, body.as_bytes(), token);
        (
            status,
            serde_json::from_slice(&text)
                .unwrap_or_else(|_| Value::String(String::from_utf8_lossy(&text).into())),
        )
    }

    /// `method path` with raw body bytes → status and body bytes.
    pub(crate) fn raw(
        &self,
        method: &str,
        path: &str,
        body: &[u8],
        token: Option<&str>,
    ) -> (u16, Vec<u8>) {
        self.send(method, path, "application/json", body, token)
    }

    /// `method path` with a body of `content_type` → status and body bytes.
    pub(crate) fn send(
        &self,
        method: &str,
        path: &str,
        content_type: &str,
        body: &[u8],
        token: Option<&str>,
    ) -> (u16, Vec<u8>) {
        let auth = token.map(|t| format!("authorization: Bearer {t}\r\n")).unwrap_or_default();
        self.send_with_headers(method, path, content_type, body, &auth)
    }

    /// `method path` with a body of `content_type` and the extra header lines `headers` (each
    /// ending in CRLF) → status and body bytes.
    pub(crate) fn send_with_headers(
        &self,
        method: &str,
        path: &str,
        content_type: &str,
        body: &[u8],
        headers: &str,
    ) -> (u16, Vec<u8>) {
        let mut stream = TcpStream::connect(&self.addr).unwrap();
        stream.set_read_timeout(Some(Duration::from_mins(1))).unwrap();
        let head = format!(
            "{method} {path} HTTP/1.1\r\nhost: {}\r\nconnection: close\r\ncontent-type: {content_type}\r\n{headers}content-length: {}\r\n\r\n",
            self.addr,
            body.len()
        );
        stream.write_all(head.as_bytes()).unwrap();
        // The server may answer (413) before reading a large body; a failed write is fine then.
        let _ = stream.write_all(body);
        let mut reply = Vec::new();
        let _ = stream.read_to_end(&mut reply);
        let split = reply.windows(4).position(|w| w == b"\r\n\r\n").unwrap();
        let head = String::from_utf8_lossy(&reply[..split]).to_string();
        let status = head.split_whitespace().nth(1).unwrap().parse().unwrap();
        let mut body = reply[split + 4..].to_vec();
        let lower = head.to_ascii_lowercase();
        if lower.contains("transfer-encoding: chunked") {
            body = dechunk(&body);
        }
        if let Some(check) = ANSWER_CHECK.get() {
            let content_type = lower
                .lines()
                .find_map(|line| line.strip_prefix("content-type:"))
                .map_or("", str::trim);
            check(method, path, status, content_type, &body);
        }
        (status, body)
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn dechunk(mut data: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    loop {
        let Some(end) = data.windows(2).position(|w| w == b"\r\n") else { return out };
        let size =
            usize::from_str_radix(std::str::from_utf8(&data[..end]).unwrap().trim(), 16).unwrap();
        if size == 0 {
            return out;
        }
        out.extend_from_slice(&data[end + 2..end + 2 + size]);
        data = &data[end + 4 + size..];
    }
}

/// A `multipart/form-data` body of named parts; returns its content type and bytes.
pub(crate) fn multipart(parts: &[(&str, &[u8])]) -> (String, Vec<u8>) {
    let boundary = "rememnav-test-boundary-7f3a9c";
    let mut body = Vec::new();
    for (name, bytes) in parts {
        body.extend_from_slice(
            format!("--{boundary}\r\ncontent-disposition: form-data; name=\"{name}\"\r\ncontent-type: application/octet-stream\r\n\r\n").as_bytes(),
        );
        body.extend_from_slice(bytes);
        body.extend_from_slice(b"\r\n");
    }
    body.extend_from_slice(format!("--{boundary}--\r\n").as_bytes());
    (format!("multipart/form-data; boundary={boundary}"), body)
}

/// The multipart form of `obs`: the JSON in `request`, raw RGB, float32 depth and (when
/// `semantics`) instance ids as binary parts; with `with_step`, the step number too.
pub(crate) fn multipart_step(
    obs: &Observation,
    semantics: bool,
    with_step: bool,
) -> (String, Vec<u8>) {
    let mut blobs: Vec<(String, Vec<u8>)> = Vec::new();
    let views: Vec<Value> = obs
        .views
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let deg = v.view.degrees();
            blobs.push((format!("rgb_{deg}"), v.rgb.get().as_slice().as_flattened().to_vec()));
            blobs.push((
                format!("depth_{deg}"),
                v.depth.as_slice().iter().flat_map(|d| d.to_le_bytes()).collect(),
            ));
            let mut view = json!({
                "label": deg,
                "rgb": {"format": "raw", "data": {"part": format!("rgb_{deg}")}},
                "depth": {"encoding": "f32le", "data": {"part": format!("depth_{deg}")}},
            });
            if semantics {
                let ids = &obs.privileged.as_ref().unwrap().semantic[i];
                blobs.push((
                    format!("sem_{deg}"),
                    ids.as_slice().iter().flat_map(|d| d.to_le_bytes()).collect(),
                ));
                view["semantics"] = json!({"part": format!("sem_{deg}")});
            }
            view
        })
        .collect();
    let request = step_request(obs, &views, with_step).to_string();
    let mut parts: Vec<(&str, &[u8])> = vec![("request", request.as_bytes())];
    parts.extend(blobs.iter().map(|(n, b)| (n.as_str(), b.as_slice())));
    multipart(&parts)
}

/// The first built-in episode of built-in house 1 with the scene's runtime at `sim`: what the
/// service tests and benchmark drive.
pub(crate) fn first_builtin_episode(
    sim: &SimConfig,
) -> (Arc<SceneRuntime>, Episode, Vec<GoalObject>) {
    let seed = builtin::SCENE_SEEDS[0];
    let scene = Arc::new(builtin::scene(seed).unwrap());
    let mut config = builtin::episode_config();
    config.per_scene = 2;
    let eps = rememnav_sim::generate_episodes(&builtin::scene_id(seed), &scene, &config).unwrap();
    let runtime = Arc::new(SceneRuntime::new(scene, sim).unwrap());
    let episode = eps.episodes[0].clone();
    let goals = eps.goals[&episode.object_category].clone();
    (runtime, episode, goals)
}

/// Standard base64 with padding.
pub(crate) fn b64(bytes: &[u8]) -> String {
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

/// How a JSON step body encodes its views.
#[derive(Debug, Clone, Copy)]
pub(crate) struct JsonViews {
    /// JPEG (quality 90) colour instead of PNG.
    pub jpeg: bool,
    /// 16-bit PNG millimetre depth instead of float32.
    pub png_depth: bool,
    /// The instance ids too (for the oracle backends).
    pub semantics: bool,
}

/// The JSON wire form of `obs` (base64 fields); with `with_step`, the step number too.
pub(crate) fn json_step(obs: &Observation, encoding: JsonViews, with_step: bool) -> Value {
    let views: Vec<Value> = obs
        .views
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let rgb = v.rgb.get();
            let (w, h) = (rgb.width(), rgb.height());
            let img =
                image::RgbImage::from_raw(w, h, rgb.as_slice().as_flattened().to_vec()).unwrap();
            let mut colour = Vec::new();
            let mut cursor = std::io::Cursor::new(&mut colour);
            if encoding.jpeg {
                image::codecs::jpeg::JpegEncoder::new_with_quality(&mut cursor, 90)
                    .encode_image(&img)
                    .unwrap();
            } else {
                img.write_to(&mut cursor, image::ImageFormat::Png).unwrap();
            }
            let depth = if encoding.png_depth {
                let mm: Vec<u16> =
                    v.depth.as_slice().iter().map(|d| (d * 1000.0).round() as u16).collect();
                let img = image::ImageBuffer::<image::Luma<u16>, _>::from_raw(w, h, mm).unwrap();
                let mut png = Vec::new();
                img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png).unwrap();
                json!({"encoding": "png16_mm", "data": b64(&png)})
            } else {
                let f: Vec<u8> = v.depth.as_slice().iter().flat_map(|d| d.to_le_bytes()).collect();
                json!({"encoding": "f32le", "data": b64(&f)})
            };
            let mut view = json!({
                "label": v.view.degrees(),
                "rgb": {"format": if encoding.jpeg { "jpeg" } else { "png" }, "data": b64(&colour)},
                "depth": depth,
            });
            if encoding.semantics {
                let ids = &obs.privileged.as_ref().unwrap().semantic[i];
                let ids: Vec<u8> = ids.as_slice().iter().flat_map(|d| d.to_le_bytes()).collect();
                view["semantics"] = json!(b64(&ids));
            }
            view
        })
        .collect();
    step_request(obs, &views, with_step)
}

/// A step request of `obs`'s pose (our frame) and `views`; with `with_step`, the step number.
fn step_request(obs: &Observation, views: &[Value], with_step: bool) -> Value {
    let p = obs.pose;
    let mut request = json!({
        "pose": {"x": p.position.x, "y": p.position.y, "z": p.position.z, "yaw_rad": p.yaw_rad},
        "views": views,
    });
    if with_step {
        request["step"] = json!(obs.step);
    }
    request
}
