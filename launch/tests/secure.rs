//! The laptop + robot deployment's security over real zenoh sessions on 127.0.0.1 with real TLS:
//! the certificates `footfall certs` makes, mutual TLS, and the generated access control.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use footfall_launch::certs::{make, secure_net, CertsArgs};
use footfall_msgs::config::NetConfig;
use footfall_msgs::net::{free_port, Node};
use footfall_msgs::secure::{cert_files, Role, Tls};
use footfall_msgs::{PlanMsg, RobotState, Topic};

/// `footfall certs --out out --robot-name robot --laptop-name laptop --days 2`.
fn args(out: PathBuf, robot: &str, laptop: &str) -> CertsArgs {
    CertsArgs {
        out,
        robot_name: robot.into(),
        laptop_name: laptop.into(),
        robot_host: vec![],
        force: false,
        days: 2,
    }
}

/// A fresh certificate folder in the temporary directory.
fn certs(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("footfall-certs-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    make(&args(dir.clone(), "footfall-robot", "footfall-laptop")).unwrap();
    dir
}

fn tls(port: u16) -> String {
    format!("tls/127.0.0.1:{port}")
}

/// The robot's node listening on TLS at `port`.
fn robot(dir: &Path, robot: &str, port: u16) -> Node {
    let mut net = secure_net(Role::Robot, dir, robot);
    net.listen = vec![tls(port)];
    Node::open("robot", &net).unwrap()
}

/// A node of `role` with the certificates in `dir`, connecting to the robot at `port`.
fn peer(role: Role, dir: &Path, robot: &str, port: u16) -> Result<Node, String> {
    let mut net = secure_net(role, dir, robot);
    net.listen = vec![tls(free_port().unwrap())];
    net.connect = vec![tls(port)];
    Node::open("laptop", &net).map_err(|e| e.to_string())
}

fn plan(period: f64) -> PlanMsg {
    PlanMsg {
        nx: 1,
        nu: 1,
        u_min: vec![0.0],
        u_max: vec![1.0],
        step_period_s: period,
        ..Default::default()
    }
}

/// Publishes plans from `from` for `for_s` seconds; how many `sub` received.
fn plans_through(from: &Node, sub: &footfall_msgs::net::Subscriber<PlanMsg>, for_s: f64) -> u64 {
    let mut p = from.publisher::<PlanMsg>(Topic::Plan).unwrap();
    let end = Instant::now() + Duration::from_secs_f64(for_s);
    let mut i = 0;
    while Instant::now() < end {
        p.publish(&mut plan(0.5), i).unwrap();
        i += 1;
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(300));
    sub.drain().len() as u64
}

#[test]
fn certs_have_the_roles_common_names_private_keys_and_refuse_to_be_overwritten() {
    let dir = certs("files");
    let names = Tls {
        dir: dir.clone(),
        role: Role::Robot,
    }
    .names()
    .unwrap();
    assert_eq!(
        (names.robot.as_str(), names.laptop.as_str()),
        ("footfall-robot", "footfall-laptop")
    );
    for role in [Role::Robot, Role::Laptop] {
        let (cert, key) = cert_files(&dir, role);
        let pem = std::fs::read_to_string(&cert).unwrap();
        assert!(pem.starts_with("-----BEGIN CERTIFICATE-----"), "{pem}");
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&key).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode, 0o600, "{}", key.display());
        }
    }
    let again = make(&args(dir.clone(), "footfall-robot", "footfall-laptop"))
        .unwrap_err()
        .to_string();
    assert!(
        again.contains("--force") && again.contains("robot-key.pem"),
        "{again}"
    );
    let same = make(&args(dir.join("x"), "same", "same"))
        .unwrap_err()
        .to_string();
    assert!(same.contains("different common names"), "{same}");
    let missing = Tls {
        dir: dir.join("nowhere"),
        role: Role::Laptop,
    }
    .names()
    .unwrap_err()
    .to_string();
    assert!(missing.contains("footfall certs --out"), "{missing}");
}

#[test]
fn over_mutual_tls_the_laptop_puts_plans_and_the_robot_its_topics_and_nothing_else() {
    let dir = certs("walk");
    let port = free_port().unwrap();
    let r = robot(&dir, "s1", port);
    let l = peer(Role::Laptop, &dir, "s1", port).unwrap();
    let mut seen = l.watch("robot").unwrap();
    assert!(
        seen.wait_alive(Duration::from_secs(10)),
        "the laptop never saw the robot"
    );
    let robot_plans = r.subscriber::<PlanMsg>(Topic::Plan).unwrap();
    let robot_states = r.subscriber::<RobotState>(Topic::State).unwrap();
    let laptop_states = l.subscriber::<RobotState>(Topic::State).unwrap();
    std::thread::sleep(Duration::from_millis(500));
    assert!(
        plans_through(&l, &robot_plans, 1.0) > 5,
        "the laptop's plans reach the robot"
    );
    let mut s = r.publisher::<RobotState>(Topic::State).unwrap();
    for i in 0..10 {
        s.publish(&mut RobotState::default(), i).unwrap();
        std::thread::sleep(Duration::from_millis(20));
    }
    let got = laptop_states.recv_timeout(Duration::from_secs(5));
    assert!(got.is_some(), "the robot's state reaches the laptop");
    // the laptop may not put the robot's topics (the robot's own states reach its own
    // subscriber in-session: drop them, and look for the laptop's by their source)
    std::thread::sleep(Duration::from_millis(300));
    robot_states.drain();
    let mut fake = l.publisher::<RobotState>(Topic::State).unwrap();
    for i in 0..20 {
        fake.publish(&mut RobotState::default(), i).unwrap();
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(500));
    let let_in: Vec<String> = robot_states
        .drain()
        .into_iter()
        .map(|m| m.header.source)
        .collect();
    assert!(let_in.is_empty(), "robot/state let in from {let_in:?}");
    assert_eq!(robot_states.invalid(), 0, "denied, not invalid");
}

#[test]
fn a_certificate_of_the_wrong_role_cannot_put_plans() {
    let dir = certs("role");
    // a laptop presenting the robot's certificate (valid, same CA, wrong common name)
    let wrong = dir.join("wrong");
    std::fs::create_dir_all(&wrong).unwrap();
    for f in ["ca.pem", "names.json"] {
        std::fs::copy(dir.join(f), wrong.join(f)).unwrap();
    }
    let (rc, rk) = cert_files(&dir, Role::Robot);
    let (lc, lk) = cert_files(&wrong, Role::Laptop);
    std::fs::copy(rc, lc).unwrap();
    std::fs::copy(rk, lk).unwrap();
    let port = free_port().unwrap();
    let r = robot(&dir, "s2", port);
    let plans = r.subscriber::<PlanMsg>(Topic::Plan).unwrap();
    let l = peer(Role::Laptop, &wrong, "s2", port).unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    assert_eq!(
        plans_through(&l, &plans, 1.5),
        0,
        "a plan of the wrong role arrived"
    );
    assert_eq!(plans.invalid(), 0, "denied, not invalid");
}

#[test]
fn no_certificate_another_cas_or_plain_tcp_cannot_reach_the_robot() {
    let dir = certs("ca1");
    let other = certs("ca2");
    let port = free_port().unwrap();
    let r = robot(&dir, "s3", port);
    let plans = r.subscriber::<PlanMsg>(Topic::Plan).unwrap();

    // a laptop certificate signed by another CA
    let foreign = peer(Role::Laptop, &other, "s3", port);
    // TLS without a client certificate: trusts the robot's CA but presents nothing
    let mut bare = NetConfig {
        robot: "s3".into(),
        listen: vec![format!("tcp/127.0.0.1:{}", free_port().unwrap())],
        connect: vec![tls(port)],
        ..NetConfig::default()
    };
    let ca = dir.join("ca.pem").to_string_lossy().into_owned();
    let cfg_path = dir.join("bare.json5");
    std::fs::write(
        &cfg_path,
        format!("{{ transport: {{ link: {{ tls: {{ root_ca_certificate: {ca:?} }} }} }} }}"),
    )
    .unwrap();
    bare.zenoh_config = Some(cfg_path);
    let bare = Node::open("bare", &bare).map_err(|e| e.to_string());
    // plain TCP to the TLS port
    let plain = Node::open(
        "plain",
        &NetConfig {
            robot: "s3".into(),
            listen: vec![format!("tcp/127.0.0.1:{}", free_port().unwrap())],
            connect: vec![format!("tcp/127.0.0.1:{port}")],
            ..NetConfig::default()
        },
    )
    .map_err(|e| e.to_string());
    for (what, node) in [
        ("another CA's", foreign),
        ("no certificate", bare),
        ("plain TCP", plain),
    ] {
        // a node that cannot even open its session has not reached the robot either
        let Ok(node) = node else { continue };
        let mut w = node.watch("robot").unwrap();
        assert!(
            !w.wait_alive(Duration::from_secs(2)),
            "{what}: the client sees the robot"
        );
        assert_eq!(
            plans_through(&node, &plans, 0.5),
            0,
            "{what}: a plan arrived"
        );
    }
}
