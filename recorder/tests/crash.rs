//! The `footfall-recorder` process killed mid-session: SIGKILL leaves a file readable up to its
//! last flushed chunk that says how much it holds; SIGINT and SIGTERM finish it with a summary.

mod common;

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use common::*;
use footfall_msgs::config::NetConfig;
use footfall_msgs::net::free_port;
use footfall_recorder::*;

const BIN: &str = env!("CARGO_BIN_EXE_footfall-recorder");

fn spawn_recorder(robot: &str, port: u16, file: &Path) -> Child {
    Command::new(BIN)
        .args(["record", "--robot", robot, "--listen"])
        .arg(format!("tcp/127.0.0.1:{port}"))
        .arg("--out")
        .arg(file)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn signal(child: &Child, sig: &str) {
    let ok = Command::new("kill")
        .args([sig, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
}

fn wait_exit(child: &mut Child) -> std::process::ExitStatus {
    let end = Instant::now() + Duration::from_secs(15);
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return s;
        }
        assert!(Instant::now() < end, "the recorder did not exit");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn sigkill_leaves_a_file_readable_up_to_the_last_flushed_chunk() {
    let robot = robot("kill");
    let dir = temp_dir("kill");
    let file = dir.join("killed.mcap");
    let port = free_port().unwrap();
    let mut child = spawn_recorder(&robot, port, &file);
    let node = publisher_node(&robot, port, "recorder");
    let sent = publish_walk(&node, 2.6, 1);
    // SIGKILL right away: whatever was not yet in a closed chunk is lost
    child.kill().unwrap();
    wait_exit(&mut child);

    let got = read_recording(&file).unwrap();
    assert!(!got.complete);
    let why = got.truncation.clone().unwrap();
    let held = got.messages.len();
    // a chunk is closed at least every second: of 2.6 s, at least the first 1.4 s are there
    assert!(
        held as f64 > 0.5 * sent.total() as f64,
        "{held} of {}: {why}",
        sent.total()
    );
    assert!(held < sent.total(), "{held}");
    // what it holds is exactly a prefix of each key's messages
    for (key, msgs) in by_key(&got) {
        assert_eq!(msgs[..], sent.bytes[&key][..msgs.len()], "{key}");
    }
    let d = got.describe();
    assert!(
        d.contains("not finished") && d.contains(&format!("holds {held} messages")),
        "{d}"
    );

    // the command line says so too
    let out = Command::new(BIN).arg("info").arg(&file).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        text.contains("not finished") && text.contains(&format!("holds {held} messages")),
        "{text}"
    );

    // and replay replays what it holds and says where it ends
    let mut o = ReplayOptions::new(
        NetConfig::loopback(&robot, free_port().unwrap(), &[]),
        &file,
    );
    o.rate = 50.0;
    o.wait_for_subscribers = Duration::ZERO;
    let r = replay(&o, &AtomicBool::new(false)).unwrap();
    assert_eq!(r.published, held as u64);
    assert!(
        !r.complete && r.recording.contains("not finished"),
        "{}",
        r.recording
    );
}

#[test]
fn sigint_and_sigterm_finish_the_file_with_a_valid_summary() {
    for sig in ["-INT", "-TERM"] {
        let robot = robot(&format!("int{}", &sig[1..]));
        let dir = temp_dir(&format!("int{}", &sig[1..]));
        let file = dir.join("finished.mcap");
        let port = free_port().unwrap();
        let mut child = spawn_recorder(&robot, port, &file);
        let node = publisher_node(&robot, port, "recorder");
        let sent = publish_walk(&node, 0.8, 1);
        // let the last messages arrive before the signal
        std::thread::sleep(Duration::from_millis(300));
        signal(&child, sig);
        let status = wait_exit(&mut child);
        let mut stdout = String::new();
        std::io::Read::read_to_string(child.stdout.as_mut().unwrap(), &mut stdout).unwrap();
        assert!(status.success(), "{sig}: {status:?}\n{stdout}");
        // the final report: counts per key and no gaps
        assert!(
            stdout.contains(&format!("{} messages received", sent.total())),
            "{stdout}"
        );
        assert!(stdout.contains("0 missing by sequence gaps"), "{stdout}");

        let got = read_recording(&file).unwrap();
        assert!(got.complete, "{sig}: {}", got.describe());
        assert_eq!(got.summary_messages, Some(sent.total() as u64));
        let bytes = std::fs::read(&file).unwrap();
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        assert_eq!(summary.channels.len(), 9);
        assert!(!summary.chunk_indexes.is_empty());
        assert_eq!(by_key(&got), sent.bytes);
    }
}
