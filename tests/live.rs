//! `rememnav eval --live`: a WebSocket client speaking Foxglove's protocol (subprotocol
//! `foxglove.sdk.v1`, as the SDK's server offers it) connects while episodes run, receives the
//! server info and the channel advertisements, subscribes, and receives a camera image and a
//! transform message of a running episode, which decode with their schemas.

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

use std::io::{BufRead, BufReader};
use std::process::Stdio;
use std::time::{Duration, Instant};

use foxglove::Decode as _;
use foxglove::messages::{CompressedImage, FrameTransforms};
use serde_json::{Value, json};
use tungstenite::Message;
use tungstenite::client::IntoClientRequest as _;

mod common;

#[test]
fn a_foxglove_client_receives_advertisements_images_and_transforms_of_a_running_episode() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let mut child = common::rememnav()
        .args(["eval", "--live", "127.0.0.1:0", "--limit", "200", "--concurrency", "1"])
        .args(["--resolution", "96x72", "--max-steps", "8", "--no-record", "--no-maps", "-q"])
        .args(["--out", out.to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The address is printed on stderr once the server listens.
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    let addr = loop {
        line.clear();
        assert!(stderr.read_line(&mut line).unwrap() > 0, "no live view address printed");
        if let Some(rest) = line.strip_prefix("live view on ws://") {
            break rest.split_whitespace().next().unwrap().to_owned();
        }
    };
    std::thread::spawn(move || std::io::copy(&mut stderr, &mut std::io::sink()));

    let mut request = format!("ws://{addr}").into_client_request().unwrap();
    request.headers_mut().insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let (mut ws, response) = tungstenite::connect(request).unwrap();
    assert_eq!(response.headers()["sec-websocket-protocol"], "foxglove.sdk.v1");
    if let tungstenite::stream::MaybeTlsStream::Plain(s) = ws.get_ref() {
        s.set_read_timeout(Some(Duration::from_mins(1))).unwrap();
    }

    let wanted = ["/views/30/image", "/tf"];
    let mut channels: Vec<(u64, String, String)> = Vec::new();
    let mut subscribed = false;
    let mut server_info = false;
    let (mut image, mut transform) = (None, None);
    let deadline = Instant::now() + Duration::from_mins(2);
    while image.is_none() || transform.is_none() {
        assert!(Instant::now() < deadline, "no image and transform in time");
        match ws.read().unwrap() {
            Message::Text(text) => {
                let v: Value = serde_json::from_str(&text).unwrap();
                match v["op"].as_str().unwrap_or("") {
                    "serverInfo" => server_info = true,
                    "advertise" => {
                        for c in v["channels"].as_array().unwrap() {
                            channels.push((
                                c["id"].as_u64().unwrap(),
                                c["topic"].as_str().unwrap().to_owned(),
                                c["schemaName"].as_str().unwrap_or("").to_owned(),
                            ));
                        }
                    }
                    _ => {}
                }
                let ready = wanted.iter().all(|t| channels.iter().any(|c| c.1 == *t));
                if ready && !subscribed {
                    let subscriptions: Vec<Value> = wanted
                        .iter()
                        .enumerate()
                        .map(|(i, t)| {
                            let id = channels.iter().find(|c| c.1 == *t).unwrap().0;
                            json!({ "id": i, "channelId": id })
                        })
                        .collect();
                    let subscribe = json!({ "op": "subscribe", "subscriptions": subscriptions });
                    ws.send(Message::text(subscribe.to_string())).unwrap();
                    subscribed = true;
                }
            }
            Message::Binary(data) => {
                // Message data: opcode 1, subscription id (u32), log time (u64), payload.
                if data.first() != Some(&1) || data.len() < 13 {
                    continue;
                }
                let subscription = u32::from_le_bytes(data[1..5].try_into().unwrap());
                let payload = &data[13..];
                match subscription {
                    0 => image = Some(CompressedImage::decode(payload).unwrap()),
                    1 => transform = Some(FrameTransforms::decode(payload).unwrap()),
                    other => panic!("a message of subscription {other}"),
                }
            }
            _ => {}
        }
    }
    assert!(server_info, "the server introduced itself");
    let schema_of = |topic: &str| channels.iter().find(|c| c.1 == topic).unwrap().2.clone();
    assert_eq!(schema_of("/views/30/image"), "foxglove.CompressedImage");
    assert_eq!(schema_of("/tf"), "foxglove.FrameTransforms");
    assert!(channels.iter().any(|c| c.1 == "/views/30/depth"), "depth is on for live view");
    let image = image.unwrap();
    assert_eq!((image.format.as_str(), image.frame_id.as_str()), ("jpeg", "camera_30"));
    let decoded = image::load_from_memory_with_format(&image.data, image::ImageFormat::Jpeg);
    assert_eq!(decoded.unwrap().width(), 96);
    let transform = transform.unwrap();
    assert_eq!(transform.transforms[0].parent_frame_id, "world");
    assert_eq!(transform.transforms[0].child_frame_id, "base");

    let _ = ws.close(None);
    let _ = child.kill();
    let _ = child.wait();
}

/// Wall time of 100 built-in episodes at 640×480 with the live view and a client subscribed to
/// every channel, at image rates of 2 and 10 steps a second and at every step's images,
/// against the same run without it; twice, interleaved (run with `--ignored --nocapture`, on a release build:
/// `REMEMNAV_LIVE_BENCH_BIN=target/release/rememnav`).
#[test]
#[ignore = "a measurement, not a check: two 100-episode runs"]
fn live_view_cost_with_a_client_subscribed_to_everything() {
    let bin = std::env::var("REMEMNAV_LIVE_BENCH_BIN").ok();
    let command = || match &bin {
        Some(path) => std::process::Command::new(path),
        None => common::rememnav(),
    };
    let dir = tempfile::tempdir().unwrap();
    let run = |live: Option<&str>| {
        let out =
            dir.path().join(live.map_or_else(|| "plain".to_owned(), |hz| format!("live-{hz}")));
        let _ = std::fs::remove_dir_all(&out);
        let mut cmd = command();
        cmd.args(["eval", "--limit", "100", "--no-record", "--no-maps", "-q", "--json"])
            .args(["--out", out.to_str().unwrap()])
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        if let Some(hz) = live {
            cmd.args(["--live", "127.0.0.1:0", "--live-image-rate", hz]);
        }
        let began = Instant::now();
        let mut child = cmd.spawn().unwrap();
        // The run's CPU time: its /proc ticks, polled until it exits (the last reading is at
        // most one poll before the end).
        let pid = child.id();
        let ticks = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
        let poller = {
            let ticks = std::sync::Arc::clone(&ticks);
            std::thread::spawn(move || {
                while let Some(t) = common::cpu_ticks(pid) {
                    ticks.store(t, std::sync::atomic::Ordering::Relaxed);
                    std::thread::sleep(Duration::from_millis(20));
                }
            })
        };
        let mut stderr = BufReader::new(child.stderr.take().unwrap());
        let mut received = 0u64;
        if live.is_some() {
            let mut line = String::new();
            let addr = loop {
                line.clear();
                assert!(stderr.read_line(&mut line).unwrap() > 0);
                if let Some(rest) = line.strip_prefix("live view on ws://") {
                    break rest.split_whitespace().next().unwrap().to_owned();
                }
            };
            let mut request = format!("ws://{addr}").into_client_request().unwrap();
            request
                .headers_mut()
                .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
            let (mut ws, _) = tungstenite::connect(request).unwrap();
            let mut subscribed = std::collections::BTreeSet::new();
            let mut next_id = 0u32;
            while let Ok(message) = ws.read() {
                match message {
                    Message::Text(text) => {
                        let v: Value = serde_json::from_str(&text).unwrap();
                        if v["op"] == "advertise" {
                            let mut subs = Vec::new();
                            for c in v["channels"].as_array().unwrap() {
                                let id = c["id"].as_u64().unwrap();
                                if subscribed.insert(id) {
                                    subs.push(json!({ "id": next_id, "channelId": id }));
                                    next_id += 1;
                                }
                            }
                            let msg = json!({ "op": "subscribe", "subscriptions": subs });
                            ws.send(Message::text(msg.to_string())).unwrap();
                        }
                    }
                    Message::Binary(_) => received += 1,
                    Message::Close(_) => break,
                    _ => {}
                }
            }
        }
        let status = child.wait().unwrap();
        let wall = began.elapsed().as_secs_f64();
        poller.join().unwrap();
        assert!(status.success());
        // Clock ticks are 1/100 s on Linux.
        let cpu = ticks.load(std::sync::atomic::Ordering::Relaxed) as f64 / 100.0;
        (format!("{wall:.1} s ({cpu:.1} s CPU)"), received)
    };
    for round in 1..=2 {
        let (plain, _) = run(None);
        println!("round {round}, 100 episodes, 640x480: {plain} without --live");
        for hz in ["2", "10", "0"] {
            let (time, received) = run(Some(hz));
            println!(
                "round {round}: {time} with a client subscribed to every channel, \
                 --live-image-rate {hz} ({received} messages received)"
            );
        }
    }
}

/// The panel ids at the leaves of a layout tree.
fn leaves(node: &Value, out: &mut Vec<String>) {
    match node {
        Value::String(id) => out.push(id.clone()),
        Value::Object(split) => {
            leaves(&split["first"], out);
            leaves(&split["second"], out);
        }
        other => panic!("not a layout node: {other}"),
    }
}

/// `docs/foxglove-layout.json`: every panel of the layout tree is configured and every
/// configured panel placed, and every topic it names is one that recordings and the live view
/// publish.
#[test]
fn the_foxglove_layout_names_only_published_topics_and_places_every_panel() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/foxglove-layout.json");
    let layout: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let mut placed = Vec::new();
    leaves(&layout["layout"], &mut placed);
    placed.sort();
    let mut configured: Vec<String> =
        layout["configById"].as_object().unwrap().keys().cloned().collect();
    configured.sort();
    assert_eq!(placed, configured);
    let mut topics: Vec<String> = ["/panorama", "/action/annotated", "/action/navigability"]
        .into_iter()
        .chain(["/action/approach", "/tf", "/scene", "/decision", "/log"])
        .map(str::to_owned)
        .collect();
    for view in [30, 90, 150, 210, 270, 330] {
        topics.push(format!("/views/{view}/image"));
        topics.push(format!("/views/{view}/depth"));
    }
    let mut named = 0;
    for (id, config) in layout["configById"].as_object().unwrap() {
        let mut names: Vec<&str> = Vec::new();
        names.extend(config["imageMode"]["imageTopic"].as_str());
        names.extend(config["topicPath"].as_str());
        names.extend(config["topicToRender"].as_str());
        if let Some(t) = config["topics"].as_object() {
            names.extend(t.keys().map(String::as_str));
        }
        assert!(!names.is_empty(), "{id} shows no topic");
        for name in names {
            assert!(topics.iter().any(|t| t == name), "{id}: {name} is not published");
            named += 1;
        }
    }
    assert!(named >= 12, "{named} topics named");
    // The six views, the panorama, the arrows, the 3D scene, the decision and the log.
    for panel in ["Image!view30", "Image!view330", "Image!panorama", "Image!annotated"] {
        assert!(configured.iter().any(|c| c == panel), "{panel}");
    }
    for panel in ["3D!scene", "RawMessages!decision", "RosOut!log"] {
        assert!(configured.iter().any(|c| c == panel), "{panel}");
    }
}
