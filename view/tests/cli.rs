//! The `footfall-view` binary: a `--help` that teaches, a clean error when the port is taken,
//! a clean exit on Ctrl-C.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const EXE: &str = env!("CARGO_BIN_EXE_footfall-view");

#[test]
fn help_says_what_it_serves_and_how_to_connect() {
    let out = Command::new(EXE).arg("--help").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for needed in [
        "--listen <HOST:PORT>",
        "127.0.0.1:8765",
        "ros2msg",
        "foxglove.SceneUpdate",
        "deploy/foxglove/footfall.json",
        "footfall sim --view",
        "Examples:",
    ] {
        assert!(text.contains(needed), "--help lacks `{needed}`:\n{text}");
    }
}

#[test]
fn a_taken_port_is_a_clean_error_that_names_it() {
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap().to_string();
    let out = Command::new(EXE)
        .args(["--listen", &addr, "--robot", "taken"])
        .env("RUST_LOG", "warn")
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!("{addr} is already in use")) && err.contains("--listen"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn ctrl_c_ends_it_cleanly() {
    let mut child = Command::new(EXE)
        .args(["--listen", "127.0.0.1:0", "--robot", "ctrlc"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    assert!(
        line.starts_with("open ws://127.0.0.1:") && line.trim_end().ends_with(" in Foxglove"),
        "{line}"
    );
    let port: u16 = line["open ws://127.0.0.1:".len()..]
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(std::net::TcpStream::connect(("127.0.0.1", port)).is_ok());
    Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    let end = Instant::now() + Duration::from_secs(15);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(Instant::now() < end, "still running 15 s after SIGINT");
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(status.success(), "{status}");
}
