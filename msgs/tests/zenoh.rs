//! Real zenoh sessions on 127.0.0.1 (multicast scouting off, a free port per test).

use std::time::Duration;

use footfall_msgs::config::NetConfig;
use footfall_msgs::net::{alive_key, free_port, Node};
use footfall_msgs::*;

/// Two connected nodes: `a` listens, `b` connects.
fn pair(robot: &str) -> (Node, Node) {
    let (pa, pb) = (free_port().unwrap(), free_port().unwrap());
    let a = Node::open("a", &NetConfig::loopback(robot, pa, &[])).unwrap();
    let b = Node::open("b", &NetConfig::loopback(robot, pb, &[pa])).unwrap();
    let mut w = b.watch("a").unwrap();
    assert!(w.wait_alive(Duration::from_secs(10)), "b never saw a");
    (a, b)
}

fn status(step: u64) -> PlannerStatus {
    PlannerStatus {
        step,
        status: "converged".into(),
        ..Default::default()
    }
}

#[test]
fn typed_messages_arrive_stamped_in_order() {
    let (a, b) = pair("t1");
    let sub = b.subscriber::<PlannerStatus>(Topic::PlannerStatus).unwrap();
    let mut publ = a.publisher::<PlannerStatus>(Topic::PlannerStatus).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    for i in 0..20 {
        publ.publish(&mut status(i), 1000 + i).unwrap();
    }
    let mut got = Vec::new();
    while got.len() < 20 {
        match sub.recv_timeout(Duration::from_secs(5)) {
            Some(m) => got.push(m),
            None => break,
        }
    }
    assert_eq!(got.len(), 20);
    for (i, m) in got.iter().enumerate() {
        assert_eq!(m.step, i as u64);
        assert_eq!(m.header.seq, i as u64);
        assert_eq!(m.header.stamp_ns, 1000 + i as u64);
        assert_eq!(m.header.source, "a");
    }
    assert_eq!(sub.invalid(), 0);
}

#[test]
fn invalid_messages_are_counted_and_dropped_and_the_subscriber_goes_on() {
    let (a, b) = pair("t2");
    let sub = b.subscriber::<PlanMsg>(Topic::Plan).unwrap();
    let mut publ = a.publisher::<PlanMsg>(Topic::Plan).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let key = Topic::Plan.key("t2");
    a.put_raw(&key, b"garbage".to_vec()).unwrap();
    a.put_raw(&key, vec![]).unwrap();
    let mut nan = PlanMsg {
        nx: 1,
        nu: 1,
        u_min: vec![0.0],
        u_max: vec![1.0],
        ..Default::default()
    };
    nan.step_period_s = f64::NAN;
    a.put_raw(&key, encode(&nan)).unwrap();
    let mut ok = nan.clone();
    ok.step_period_s = 0.7;
    publ.publish(&mut ok, 5).unwrap();
    let m = sub
        .recv_timeout(Duration::from_secs(5))
        .expect("the valid plan");
    assert_eq!(m.step_period_s, 0.7);
    // the raw puts travel at another priority than the plan publisher: they may arrive later
    let end = std::time::Instant::now() + Duration::from_secs(5);
    while sub.invalid() < 3 && std::time::Instant::now() < end {
        assert!(sub.recv_timeout(Duration::from_millis(50)).is_none());
    }
    assert_eq!(sub.invalid(), 3);
    assert_eq!(sub.received(), 1);
}

/// The flood of issue 15: garbage on `plan` from a peer that may publish there must not crowd
/// the valid plan out of the subscriber's drop-oldest queue of 8 (it did when samples were
/// queued before they were validated).
#[test]
fn garbage_on_a_control_path_topic_cannot_evict_a_valid_message() {
    let (a, b) = pair("t6");
    let sub = b.subscriber::<PlanMsg>(Topic::Plan).unwrap();
    let mut publ = a.publisher::<PlanMsg>(Topic::Plan).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let mut ok = PlanMsg {
        nx: 1,
        nu: 1,
        u_min: vec![0.0],
        u_max: vec![1.0],
        step_period_s: 0.7,
        ..Default::default()
    };
    publ.publish(&mut ok, 5).unwrap();
    let key = Topic::Plan.key("t6");
    for i in 0..10_000u32 {
        a.put_raw(&key, i.to_le_bytes().to_vec()).unwrap();
    }
    // wait for the flood to arrive (puts may be dropped under congestion: not all need to)
    std::thread::sleep(Duration::from_millis(1000));
    let (mut seen, mut still) = (sub.invalid(), 0);
    while still < 10 {
        std::thread::sleep(Duration::from_millis(100));
        let n = sub.invalid();
        still = if n == seen { still + 1 } else { 0 };
        seen = n;
    }
    let m = sub.latest().expect("the valid plan survives the flood");
    assert_eq!(m.step_period_s, 0.7);
    assert_eq!(sub.received(), 1);
    assert!(
        sub.invalid() >= 100 * net::CONTROL_DEPTH as u64,
        "only {} of the garbage arrived",
        sub.invalid()
    );
}

#[test]
fn liveliness_tells_when_a_node_goes_away() {
    let (a, b) = pair("t3");
    let mut w = b.watch("a").unwrap();
    assert!(w.wait_alive(Duration::from_secs(5)));
    a.close().unwrap();
    let end = std::time::Instant::now() + Duration::from_secs(10);
    while w.alive() && std::time::Instant::now() < end {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(!w.alive(), "{} still alive", alive_key("t3", "a"));
}

#[test]
fn control_path_keeps_the_newest_messages() {
    let (a, b) = pair("t4");
    let sub = b.subscriber::<Impact>(Topic::Impact).unwrap();
    let mut publ = a.publisher::<Impact>(Topic::Impact).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    for i in 0..100 {
        publ.publish(
            &mut Impact {
                step: i,
                ..Default::default()
            },
            i,
        )
        .unwrap();
    }
    // the control path drops rather than queues under congestion, so on a loaded machine the
    // burst's last few may never leave the publisher (CI saw step 87 as the newest); one more
    // after the burst has drained always goes out, and must be what the ring ends with
    std::thread::sleep(Duration::from_millis(500));
    publ.publish(
        &mut Impact {
            step: 100,
            ..Default::default()
        },
        100,
    )
    .unwrap();
    std::thread::sleep(Duration::from_millis(500));
    let mut steps = Vec::new();
    while let Some(m) = sub.try_recv() {
        steps.push(m.step);
    }
    assert!(
        !steps.is_empty() && steps.len() <= net::CONTROL_DEPTH,
        "{steps:?}"
    );
    assert!(steps.windows(2).all(|w| w[0] < w[1]), "in order: {steps:?}");
    assert_eq!(
        *steps.last().unwrap(),
        100,
        "the newest survives: {steps:?}"
    );
}

#[test]
fn a_bad_config_file_names_the_file_and_the_problem() {
    let p = std::env::temp_dir().join(format!("footfall-bad-{}.json5", std::process::id()));
    std::fs::write(&p, "{ robot: 'x', listn: [] }").unwrap();
    let e = config::load::<NetConfig>(&p).unwrap_err().to_string();
    assert!(
        e.contains("listn") && e.contains(&p.display().to_string()),
        "{e}"
    );
    let ok = config::load::<NetConfig>(&{
        std::fs::write(&p, "{ robot: 'x', listen: ['tcp/127.0.0.1:7448'] }").unwrap();
        p.clone()
    })
    .unwrap();
    assert_eq!(ok.listen, vec!["tcp/127.0.0.1:7448"]);
}
