//! A Foxglove WebSocket client against the live view, over real zenoh on 127.0.0.1 (multicast
//! off, a free port per test) and a real WebSocket: the server's info, every stack topic's
//! advertisement with its schema, a subscription, and the message decoded with the schema the
//! server advertised (by footfall's decoder and by Python's mcap-ros2-support, which knows
//! nothing of footfall but that schema text).

use std::collections::BTreeMap;
use std::io::ErrorKind;
use std::net::TcpStream;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use footfall_msgs::config::NetConfig;
use footfall_msgs::net::{free_port, Node};
use footfall_msgs::*;
use footfall_view::{scene_topic, View, ViewConfig};
use foxglove::messages::SceneUpdate;
use foxglove::Decode;
use serde_json::{json, Value};
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message as Ws, WebSocket};

/// A robot name no other test uses.
fn robot(test: &str) -> String {
    format!("{test}{}", std::process::id())
}

/// The view on a free WebSocket port, listening for zenoh on a free port; that port.
fn start_view(robot: &str) -> (View, u16) {
    let zport = free_port().unwrap();
    let cfg = ViewConfig {
        listen: "127.0.0.1:0".into(),
        net: NetConfig::loopback(robot, zport, &[]),
        ..ViewConfig::default()
    };
    (View::start(&cfg).unwrap(), zport)
}

/// The compass gait walker's robot/state with both feet near the ground.
fn state(step: u64) -> RobotState {
    RobotState {
        step,
        time_in_step_s: 0.25,
        mode: 0,
        stance_x: 1.5,
        stance_z: 0.0,
        hip_x: 1.3,
        hip_z: 0.98,
        phi: vec![0.2, -2.9],
        dphi: vec![-1.1, 0.4],
        energy_j: 151.25,
        ..Default::default()
    }
}

/// Publishes a valid message on every topic every 50 ms until stopped.
struct Traffic {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<Node>>,
}

impl Traffic {
    fn start(robot: &str, view_port: u16) -> Traffic {
        let node = Node::open(
            "test-pub",
            &NetConfig::loopback(robot, free_port().unwrap(), &[view_port]),
        )
        .unwrap();
        let mut ready = node.watch("view/ready").unwrap();
        assert!(
            ready.wait_alive(Duration::from_secs(10)),
            "the view never got ready"
        );
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let thread = std::thread::spawn(move || {
            let mut p = Pubs::new(&node);
            let mut i = 0;
            while !flag.load(Ordering::Relaxed) {
                p.all(i);
                i += 1;
                std::thread::sleep(Duration::from_millis(50));
            }
            drop(p);
            node
        });
        Traffic {
            stop,
            thread: Some(thread),
        }
    }
}

impl Drop for Traffic {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join().map(|n| n.close());
        }
    }
}

/// One publisher per topic.
struct Pubs {
    feedback: net::Publisher<Feedback>,
    state: net::Publisher<RobotState>,
    impact: net::Publisher<Impact>,
    scan: net::Publisher<Scan>,
    map: net::Publisher<TerrainMap>,
    cost: net::Publisher<TerrainCost>,
    plan: net::Publisher<PlanMsg>,
    status: net::Publisher<PlannerStatus>,
    truth: net::Publisher<SimTruth>,
    config: net::Publisher<NodeConfig>,
}

impl Pubs {
    fn new(node: &Node) -> Pubs {
        fn p<M: Message>(node: &Node, t: Topic) -> net::Publisher<M> {
            let p = node.publisher(t).unwrap();
            assert!(p.wait_for_subscribers(Duration::from_secs(10)), "{t:?}");
            p
        }
        Pubs {
            feedback: p(node, Topic::Feedback),
            state: p(node, Topic::State),
            impact: p(node, Topic::Impact),
            scan: p(node, Topic::Scan),
            map: p(node, Topic::Map),
            cost: p(node, Topic::Cost),
            plan: p(node, Topic::Plan),
            status: p(node, Topic::PlannerStatus),
            truth: p(node, Topic::Truth),
            config: p(node, Topic::Config),
        }
    }

    fn all(&mut self, i: u64) {
        let t = 1_000_000 * i;
        let ok = [
            self.feedback.publish(
                &mut Feedback {
                    position: vec![0.2, -3.1],
                    velocity: vec![-1.0, 0.5],
                    effort: vec![0.0, 1.5],
                    imu_angle: 0.2,
                    imu_rate: -1.0,
                    contact: [true, false],
                    ..Default::default()
                },
                t,
            ),
            self.state.publish(&mut state(i), t),
            self.impact.publish(
                &mut Impact {
                    step: i,
                    model: "cgw".into(),
                    x: vec![1.0, 0.5, -1.4, -0.3],
                    u: vec![0.0; 6],
                    ..Default::default()
                },
                t,
            ),
            self.scan.publish(
                &mut Scan {
                    sensor_x: 1.3,
                    sensor_z: 0.98,
                    range_max: 3.5,
                    fov: 0.8,
                    mount_pitch: 0.72,
                    angles: vec![-0.4, 0.0, 0.4],
                    ranges: vec![1.2, 1.6, f64::INFINITY],
                    ..Default::default()
                },
                t,
            ),
            self.map.publish(
                &mut TerrainMap {
                    x0: 0.0,
                    dx: 0.1,
                    heights: vec![0.0; 3],
                    variances: vec![1e-4; 3],
                    flags: vec![1, 1, 2],
                    extent_min: 0.0,
                    extent_max: 0.3,
                    profile_x: vec![-2.0, 12.0],
                    profile_z: vec![0.0, 0.0],
                    gaps: vec![6.35, 6.45],
                    ..Default::default()
                },
                t,
            ),
            self.cost.publish(
                &mut TerrainCost {
                    x: vec![0.0, 1.0],
                    cost: vec![0.0, 0.5],
                    ..Default::default()
                },
                t,
            ),
            self.plan.publish(
                &mut PlanMsg {
                    first_step: i + 1,
                    nx: 1,
                    nu: 1,
                    x: vec![0.5, 0.5],
                    u: vec![0.0, 0.0],
                    k: vec![0.0, 0.0],
                    u_min: vec![-1.0],
                    u_max: vec![1.0],
                    footholds: vec![2.0, 2.5],
                    energy: vec![150.0, 151.0],
                    status: "converged".into(),
                    ..Default::default()
                },
                t,
            ),
            self.status.publish(
                &mut PlannerStatus {
                    step: i,
                    solve_time_s: 0.012,
                    status: "converged".into(),
                    ..Default::default()
                },
                t,
            ),
            self.truth.publish(
                &mut SimTruth {
                    step: i,
                    stance_x: 1.5,
                    phi: vec![0.2, -2.9],
                    dphi: vec![-1.1, 0.4],
                    energy_j: 151.0,
                    ..Default::default()
                },
                t,
            ),
            self.config.publish(
                &mut NodeConfig {
                    node: "planner".into(),
                    json: r#"{"model":"cgw"}"#.into(),
                    ..Default::default()
                },
                t,
            ),
        ];
        assert!(ok.iter().all(Result::is_ok));
    }
}

/// A Foxglove client: WebSocket on the view's port, offering the specification's subprotocol
/// name and the SDK's; returns the socket and the subprotocol the server chose.
fn connect(port: u16) -> (WebSocket<TcpStream>, String) {
    let stream = TcpStream::connect(("127.0.0.1", port)).unwrap();
    let mut req = format!("ws://127.0.0.1:{port}")
        .into_client_request()
        .unwrap();
    req.headers_mut().insert(
        "sec-websocket-protocol",
        "foxglove.websocket.v1, foxglove.sdk.v1".parse().unwrap(),
    );
    let (ws, resp) = tungstenite::client(req, stream).unwrap();
    // short reads from here on, so the test can watch its deadlines
    ws.get_ref()
        .set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let chosen = resp
        .headers()
        .get("sec-websocket-protocol")
        .and_then(|v| v.to_str().ok())
        .unwrap_or_default()
        .to_owned();
    (ws, chosen)
}

/// The next frame, or None after a read timeout.
fn next(ws: &mut WebSocket<TcpStream>) -> Option<Ws> {
    match ws.read() {
        Ok(m) => Some(m),
        Err(tungstenite::Error::Io(e))
            if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) =>
        {
            None
        }
        Err(e) => panic!("WebSocket: {e}"),
    }
}

#[test]
fn a_foxglove_client_gets_every_topic_with_its_schema_and_decodes_a_message() {
    let robot = robot("fox");
    let (view, zport) = start_view(&robot);
    let (mut ws, chosen) = connect(view.port());
    assert_eq!(chosen, "foxglove.sdk.v1", "the inline-schema protocol");

    // garbage on a topic is counted and dropped, never advertised nor forwarded
    let traffic_node = Node::open(
        "test-garbage",
        &NetConfig::loopback(&robot, free_port().unwrap(), &[zport]),
    )
    .unwrap();
    let mut ready = traffic_node.watch("view/ready").unwrap();
    assert!(ready.wait_alive(Duration::from_secs(10)));
    let end = Instant::now() + Duration::from_secs(10);
    while view.counts().invalid == 0 && Instant::now() < end {
        traffic_node
            .put_raw(&Topic::Truth.key(&robot), b"garbage".to_vec())
            .unwrap();
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(view.counts().invalid >= 1);
    assert!(!view.topics().contains(&Topic::Truth.key(&robot)));
    let _traffic = Traffic::start(&robot, zport);

    // serverInfo first, then an advertisement of every topic as it appears
    let mut info = None;
    let mut channels: BTreeMap<String, Value> = BTreeMap::new();
    let wanted: Vec<String> = TOPICS.iter().map(|t| t.0.key(&robot)).collect();
    let scene = scene_topic(&robot);
    let end = Instant::now() + Duration::from_secs(30);
    while Instant::now() < end
        && !(wanted.iter().all(|k| channels.contains_key(k)) && channels.contains_key(&scene))
    {
        let Some(Ws::Text(t)) = next(&mut ws) else {
            continue;
        };
        let v: Value = serde_json::from_str(t.as_str()).unwrap();
        match v["op"].as_str() {
            Some("serverInfo") => info = Some(v),
            Some("advertise") => {
                assert!(info.is_some(), "serverInfo comes first");
                for c in v["channels"].as_array().unwrap() {
                    channels.insert(c["topic"].as_str().unwrap().to_owned(), c.clone());
                }
            }
            _ => {}
        }
    }
    let info = info.expect("serverInfo");
    assert_eq!(info["name"], "footfall-view");
    assert_eq!(info["metadata"]["robot"], json!(robot));
    for (topic, type_name, schema) in TOPICS {
        let key = topic.key(&robot);
        let c = channels
            .get(&key)
            .unwrap_or_else(|| panic!("{key} not advertised; got {:?}", channels.keys()));
        assert_eq!(c["encoding"], "cdr", "{key}");
        assert_eq!(c["schemaName"], *type_name, "{key}");
        assert_eq!(c["schemaEncoding"], "ros2msg", "{key}");
        assert_eq!(c["schema"], *schema, "{key}");
    }
    let s = &channels[&scene];
    assert_eq!(
        (s["schemaName"].as_str(), s["encoding"].as_str()),
        (Some("foxglove.SceneUpdate"), Some("protobuf"))
    );

    // subscribe to robot/state and to the scene
    let state_ch = &channels[&Topic::State.key(&robot)];
    ws.send(Ws::Text(
        json!({"op": "subscribe", "subscriptions": [
            {"id": 1, "channelId": state_ch["id"]},
            {"id": 2, "channelId": s["id"]},
        ]})
        .to_string()
        .into(),
    ))
    .unwrap();
    let mut got: BTreeMap<u32, Vec<u8>> = BTreeMap::new();
    let end = Instant::now() + Duration::from_secs(20);
    while got.len() < 2 && Instant::now() < end {
        let Some(Ws::Binary(b)) = next(&mut ws) else {
            continue;
        };
        // message data: opcode 1, subscription id (u32 LE), log time (u64 LE), payload
        assert_eq!(b[0], 0x01, "message data");
        let sub = u32::from_le_bytes(b[1..5].try_into().unwrap());
        got.entry(sub).or_insert_with(|| b[13..].to_vec());
    }
    let payload = got.get(&1).expect("a robot/state message");

    // the schema names footfall's RobotState: footfall's decoder reads the payload as one
    assert_eq!(state_ch["schemaName"], RobotState::TYPE_NAME);
    let msg: RobotState = decode(payload).unwrap();
    let mut want = state(msg.step);
    want.header = msg.header.clone();
    assert_eq!(msg, want);
    assert_eq!(msg.header.source, "test-pub");

    // and so does Python's mcap-ros2-support, from the advertised schema text alone
    let cases = json!([{
        "type": state_ch["schemaName"],
        "schema": state_ch["schema"],
        "cdr": payload.iter().map(|b| format!("{b:02x}")).collect::<String>(),
        "expected": serde_json::to_value(&msg).unwrap(),
    }]);
    if let Err(report) = testing::check_cdr(&cases) {
        panic!("the independent decoder disagrees:\n{report}");
    }

    // the scene draws the walker of that state, the mapped terrain and the plan's footholds
    let update = SceneUpdate::decode(got.get(&2).expect("a scene update").as_slice()).unwrap();
    let ids: Vec<&str> = update.entities.iter().map(|e| e.id.as_str()).collect();
    for id in [
        "walker",
        "walker/truth",
        "terrain/map",
        "plan/footholds",
        "scan/rays",
    ] {
        assert!(ids.contains(&id), "{id} missing from {ids:?}");
    }
    let foot = &update
        .entities
        .iter()
        .find(|e| e.id == "plan/footholds")
        .unwrap();
    assert_eq!(foot.spheres.len(), 2);
    assert!(view.counts().forwarded > 0 && view.counts().scenes > 0);
    view.stop();
}

#[test]
fn a_client_offering_no_protocol_the_server_speaks_is_refused() {
    let (view, _) = start_view(&robot("refuse"));
    let stream = TcpStream::connect(("127.0.0.1", view.port())).unwrap();
    let mut req = format!("ws://127.0.0.1:{}", view.port())
        .into_client_request()
        .unwrap();
    req.headers_mut().insert(
        "sec-websocket-protocol",
        "some.other.protocol".parse().unwrap(),
    );
    assert!(tungstenite::client(req, stream).is_err());
}
