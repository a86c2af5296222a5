//! Record → read back → replay, byte for byte, over real zenoh sessions on 127.0.0.1.

mod common;

use std::collections::BTreeMap;
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use common::*;
use footfall_msgs::config::NetConfig;
use footfall_msgs::net::{free_port, Node};
use footfall_msgs::Topic;
use footfall_recorder::*;
use zenoh::Wait;

#[test]
fn recorded_messages_read_back_and_replay_byte_for_byte() {
    let robot = robot("rt");
    let dir = temp_dir("rt");
    let file = dir.join("walk.mcap");
    let (rec, port) = start_recorder(&robot, &file);
    let node = publisher_node(&robot, port, "recorder");
    let sent = publish_walk(&node, 1.5, 1);
    wait_for(sent.total() as u64, || rec.report().received);
    let report = rec.stop().unwrap();
    assert_eq!(report.received, sent.total() as u64, "{}", report.table());
    assert_eq!(report.files, vec![file.clone()]);

    // read back: every key, every message, byte for byte and in order; publish_time = stamp
    let got = read_recording(&file).unwrap();
    assert!(got.complete, "{}", got.describe());
    assert_eq!(got.summary_messages, Some(sent.total() as u64));
    assert_eq!(by_key(&got), sent.bytes);
    assert_eq!(got.channels.len(), 9);
    for c in got.channels.values() {
        assert_eq!(check_channel(c).unwrap(), Topic::from_key(&c.topic));
        assert_eq!(c.message_encoding, "cdr");
        assert_eq!(c.schema.as_ref().unwrap().1, "ros2msg");
    }
    for m in &got.messages {
        let h = parse_header(&m.data).unwrap();
        assert_eq!(m.publish_time, h.stamp_ns);
        assert_eq!(m.sequence as u64, h.seq);
    }

    // replay onto a fresh session: what arrives is what was recorded, per key in order
    let rx_port = free_port().unwrap();
    let rx = Node::open("rx", &NetConfig::loopback(&robot, rx_port, &[])).unwrap();
    let arrived: Arc<Mutex<BTreeMap<String, Vec<Vec<u8>>>>> = Default::default();
    let a = arrived.clone();
    let _sub = rx
        .session()
        .declare_subscriber("footfall/**")
        .callback(move |s| {
            a.lock()
                .unwrap()
                .entry(s.key_expr().as_str().to_owned())
                .or_default()
                .push(s.payload().to_bytes().into_owned());
        })
        .wait()
        .unwrap();
    let mut o = ReplayOptions::new(
        NetConfig::loopback(&robot, free_port().unwrap(), &[rx_port]),
        &file,
    );
    o.rate = 3.0;
    o.wait_for_subscribers = Duration::from_secs(10);
    let r = replay(&o, &AtomicBool::new(false)).unwrap();
    assert_eq!(r.published, sent.total() as u64);
    assert!(
        r.complete && r.recording.contains("complete"),
        "{}",
        r.recording
    );
    // Paced replay cannot run ahead of the recorded times: the messages span (last - first)
    // log time, so at rate 3 the replay takes at least a third of that. No upper bound: how
    // much longer a busy machine takes is a timing, and timings are not asserted in tests.
    let times = || got.messages.iter().map(|m| m.log_time);
    let span_s = (times().max().unwrap() - times().min().unwrap()) as f64 * 1e-9;
    assert!(span_s > 1.0, "the walk spans {span_s} s");
    assert!(
        r.wall_s >= span_s / 3.0 * 0.99,
        "{} s for {span_s} s at rate 3",
        r.wall_s
    );
    wait_for(sent.total() as u64, || {
        arrived
            .lock()
            .unwrap()
            .values()
            .map(|v| v.len() as u64)
            .sum()
    });
    assert_eq!(*arrived.lock().unwrap(), sent.bytes);
}

#[test]
fn zero_loss_at_the_sims_full_rates() {
    let robot = robot("zl");
    let dir = temp_dir("zl");
    let file = dir.join("rates.mcap");
    let (rec, port) = start_recorder(&robot, &file);
    let node = publisher_node(&robot, port, "recorder");
    let sent = publish_walk(&node, 3.0, 1);
    wait_for(sent.total() as u64, || rec.report().received);
    let report = rec.stop().unwrap();
    let fb = Topic::Feedback.key(&robot);
    assert_eq!(sent.bytes[&fb].len(), 3000);
    for (key, msgs) in &sent.bytes {
        let t = &report.topics[key];
        assert_eq!(t.received, msgs.len() as u64, "{key}\n{}", report.table());
        assert_eq!((t.gaps, t.missing, t.out_of_order), (0, 0, 0), "{key}");
        assert_eq!(t.sources, 1);
    }
    assert_eq!(report.missing(), 0);
    // received 1 kHz over ~3 s, and the file holds it all
    assert!(report.duration_s > 2.5, "{}", report.duration_s);
    let got = read_recording(&file).unwrap();
    assert_eq!(got.messages.len(), sent.total());
    // chunks were closed by time (about 1 per second), not only at the end
    assert!(report.chunks_flushed >= 2, "{}", report.chunks_flushed);
}

#[test]
fn sequence_gaps_and_unknown_keys_are_reported() {
    let robot = robot("gap");
    let dir = temp_dir("gap");
    let file = dir.join("gaps.mcap");
    let (rec, port) = start_recorder(&robot, &file);
    let node = publisher_node(&robot, port, "recorder");
    std::thread::sleep(Duration::from_millis(200));
    let key = Topic::PlannerStatus.key(&robot);
    // seq 0, 1, a hole of 3, 5, 6, then the publisher restarts at 0
    for seq in [0u64, 1, 5, 6, 0] {
        let m = footfall_msgs::PlannerStatus {
            header: footfall_msgs::Header {
                stamp_ns: 100 + seq,
                seq,
                source: "planner".into(),
            },
            ..Default::default()
        };
        node.put_raw(&key, footfall_msgs::encode(&m)).unwrap();
    }
    let other = format!("footfall/{robot}/debug/text");
    node.put_raw(&other, b"not cdr".to_vec()).unwrap();
    wait_for(6, || rec.report().received);
    let report = rec.stop().unwrap();
    let t = &report.topics[&key];
    assert_eq!(
        (t.received, t.gaps, t.missing, t.out_of_order),
        (5, 1, 3, 1),
        "{}",
        report.table()
    );
    let u = &report.topics[&other];
    assert_eq!((u.received, u.no_header, u.type_name.clone()), (1, 1, None));
    // the unknown key is recorded raw, on a channel without schema
    let got = read_recording(&file).unwrap();
    let c = got.channels.values().find(|c| c.topic == other).unwrap();
    assert_eq!(c.schema, None);
    assert_eq!(check_channel(c), Ok(None));
    assert_eq!(by_key(&got)[&other], vec![b"not cdr".to_vec()]);
}

#[test]
fn splits_by_duration_and_by_size_lose_nothing() {
    let robot = robot("split");
    let dir = temp_dir("split");
    for (name, size, secs) in [("dur", None, Some(0.5)), ("size", Some(40_000u64), None)] {
        let out = dir.join(format!("{name}.mcap"));
        let port = free_port().unwrap();
        let mut o = RecordOptions::new(NetConfig::loopback(&robot, port, &[]), &out);
        o.split_size = size;
        o.split_duration = secs.map(Duration::from_secs_f64);
        o.node_name = format!("rec-{name}");
        let rec = Recorder::start(&o).unwrap();
        let node = publisher_node(&robot, port, &o.node_name);
        let sent = publish_walk(&node, 1.6, 1);
        wait_for(sent.total() as u64, || rec.report().received);
        let report = rec.stop().unwrap();
        node.close().unwrap();
        assert!(report.files.len() >= 3, "{name}: {:?}", report.files);
        assert_eq!(report.files[0], split_path(&out, 0));
        let mut all: BTreeMap<String, Vec<Vec<u8>>> = BTreeMap::new();
        for f in &report.files {
            let r = read_recording(f).unwrap();
            assert!(r.complete, "{}", r.describe());
            if let Some(s) = size {
                // about the size asked for: within one chunk (one second of traffic)
                assert!(r.file_bytes < s + 200_000, "{} bytes", r.file_bytes);
            }
            for (k, v) in by_key(&r) {
                all.entry(k).or_default().extend(v);
            }
        }
        assert_eq!(all, sent.bytes, "{name}");
    }
}

#[test]
fn replay_selects_keys_skips_the_start_and_loops() {
    let robot = robot("sel");
    let dir = temp_dir("sel");
    let file = dir.join("sel.mcap");
    let (rec, port) = start_recorder(&robot, &file);
    let node = publisher_node(&robot, port, "recorder");
    let sent = publish_walk(&node, 0.6, 1);
    wait_for(sent.total() as u64, || rec.report().received);
    rec.stop().unwrap();
    let got = read_recording(&file).unwrap();
    let net = || NetConfig::loopback(&robot, free_port().unwrap(), &[]);

    let mut o = ReplayOptions::new(net(), &file);
    o.topics = vec![format!("footfall/{robot}/robot/*")];
    o.start_offset_s = 0.3;
    o.rate = 5.0;
    o.wait_for_subscribers = Duration::ZERO;
    let r = replay(&o, &AtomicBool::new(false)).unwrap();
    let first = got
        .messages
        .iter()
        .filter(|m| m.topic.contains("/robot/"))
        .map(|m| m.log_time)
        .min()
        .unwrap();
    let expected = got
        .messages
        .iter()
        .filter(|m| m.topic.contains("/robot/") && m.log_time >= first + 300_000_000)
        .count() as u64;
    assert_eq!(r.published, expected);
    assert!(
        r.per_topic.keys().all(|k| k.contains("/robot/")),
        "{:?}",
        r.per_topic
    );

    // an offset past the end, a bad rate and a key with no messages are clear errors
    o.start_offset_s = 100.0;
    let e = replay(&o, &AtomicBool::new(false)).unwrap_err().to_string();
    assert!(e.contains("past the end"), "{e}");
    o.start_offset_s = 0.0;
    o.rate = 0.0;
    assert!(replay(&o, &AtomicBool::new(false))
        .unwrap_err()
        .to_string()
        .contains("rate"));
    o.rate = 1.0;
    o.topics = vec!["footfall/nobody/**".into()];
    let e = replay(&o, &AtomicBool::new(false)).unwrap_err().to_string();
    assert!(e.contains("holds no messages"), "{e}");

    // looping goes round until stopped
    let mut o = ReplayOptions::new(net(), &file);
    o.rate = 20.0;
    o.looping = true;
    o.wait_for_subscribers = Duration::ZERO;
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let t = std::thread::spawn(move || replay(&o, &s).unwrap());
    std::thread::sleep(Duration::from_millis(300));
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let r = t.join().unwrap();
    assert!(r.passes >= 2 && r.stopped, "{r:?}");
}
