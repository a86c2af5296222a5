//! `footfall sim --view`: the stack with the live view, as a new user runs it. It prints the
//! address to open, waits for Foxglove, and the client then sees the walk: every stack topic
//! advertised with its schema, and scene updates that follow the walker. Real processes, real
//! zenoh on 127.0.0.1 (multicast off), a real WebSocket client.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, ErrorKind};
use std::net::TcpStream;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use footfall_msgs::net::free_port;
use footfall_msgs::{Topic, TOPICS};
use serde_json::Value;
use tungstenite::client::IntoClientRequest;
use tungstenite::Message as Ws;

#[test]
fn footfall_sim_view_waits_for_foxglove_which_then_watches_the_walk() {
    let port = free_port().unwrap();
    let dir = std::env::temp_dir().join(format!("footfall-view-sim-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut child = Command::new(env!("CARGO_BIN_EXE_footfall"))
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
        .args([
            "sim",
            "--steps",
            "4",
            "--terrain",
            "flat",
            "--no-record",
            "--json",
        ])
        .args(["--view", &format!("127.0.0.1:{port}"), "--run-dir"])
        .arg(&dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // the address to open, on stderr, before the walk
    let mut err = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    while !line.starts_with("open ") {
        line.clear();
        assert!(
            err.read_line(&mut line).unwrap() > 0,
            "footfall sim ended before printing the address; view.log:\n{}",
            std::fs::read_to_string(dir.join("view.log")).unwrap_or_default()
        );
    }
    assert_eq!(
        line.trim_end(),
        format!("open ws://127.0.0.1:{port} in Foxglove")
    );
    std::thread::spawn(move || std::io::copy(&mut err, &mut std::io::sink()));
    // nothing walks until Foxglove connects
    std::thread::sleep(Duration::from_millis(500));
    assert!(
        !dir.join("sim.log").exists(),
        "the nodes started before a client connected"
    );

    let stream = TcpStream::connect(("127.0.0.1", port)).unwrap();
    let mut req = format!("ws://127.0.0.1:{port}")
        .into_client_request()
        .unwrap();
    req.headers_mut()
        .insert("sec-websocket-protocol", "foxglove.sdk.v1".parse().unwrap());
    let (mut ws, _) = tungstenite::client(req, stream).unwrap();
    ws.get_ref()
        .set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let mut channels: BTreeMap<String, Value> = BTreeMap::new();
    let mut subscribed = false;
    let mut scenes = 0;
    let end = Instant::now() + Duration::from_secs(120);
    loop {
        match ws.read() {
            Ok(Ws::Text(t)) => {
                let v: Value = serde_json::from_str(t.as_str()).unwrap();
                if v["op"] == "advertise" {
                    for c in v["channels"].as_array().unwrap() {
                        channels.insert(c["topic"].as_str().unwrap().to_owned(), c.clone());
                    }
                }
            }
            Ok(Ws::Binary(_)) => scenes += 1,
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
            // the stack ended and took the view with it
            Err(_) => break,
        }
        if !subscribed {
            if let Some(c) = channels.get("footfall/sim/view/scene") {
                let sub = serde_json::json!({"op": "subscribe",
                    "subscriptions": [{"id": 1, "channelId": c["id"]}]});
                ws.send(Ws::Text(sub.to_string().into())).unwrap();
                subscribed = true;
            }
        }
        assert!(Instant::now() < end, "the walk did not end in 120 s");
    }
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["steps"], 4, "{summary}");
    assert_eq!(summary["falls"], 0, "{summary}");
    // the sim announces its configuration once a second: a short walk may end before it does
    for (topic, type_name, _) in TOPICS.iter().filter(|t| t.0 != Topic::Config) {
        let c = channels
            .get(&topic.key("sim"))
            .unwrap_or_else(|| panic!("{topic:?} not advertised: {:?}", channels.keys()));
        assert_eq!(c["schemaName"], *type_name);
    }
    assert!(scenes > 0, "no scene update reached the client");
}
