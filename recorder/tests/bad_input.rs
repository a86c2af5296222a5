//! Files that are not footfall recordings: a clear error from the reader, replay, report and the
//! command line, never a panic.

mod common;

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;
use std::sync::atomic::AtomicBool;

use common::*;
use footfall_msgs::config::NetConfig;
use footfall_msgs::net::free_port;
use footfall_msgs::*;
use footfall_recorder::*;

const BIN: &str = env!("CARGO_BIN_EXE_footfall-recorder");

/// An MCAP file with one message on `key` under the given schema.
fn write_mcap(path: &Path, key: &str, schema: Option<(&str, &str, &str)>, data: &[u8]) {
    let mut w = mcap::Writer::new(std::io::BufWriter::new(
        std::fs::File::create(path).unwrap(),
    ))
    .unwrap();
    let sid = match schema {
        Some((name, enc, text)) => w.add_schema(name, enc, text.as_bytes()).unwrap(),
        None => 0,
    };
    let cid = w.add_channel(sid, key, "cdr", &BTreeMap::new()).unwrap();
    w.write_to_known_channel(
        &mcap::records::MessageHeader {
            channel_id: cid,
            sequence: 0,
            log_time: 1,
            publish_time: 1,
        },
        data,
    )
    .unwrap();
    w.finish().unwrap();
}

fn replay_file(path: &Path) -> Result<ReplayReport, RecorderError> {
    let mut o = ReplayOptions::new(NetConfig::loopback("bad", free_port().unwrap(), &[]), path);
    o.wait_for_subscribers = std::time::Duration::ZERO;
    replay(&o, &AtomicBool::new(false))
}

fn cli_error(args: &[&str], path: &Path) -> String {
    let out = Command::new(BIN).args(args).arg(path).output().unwrap();
    assert!(!out.status.success(), "{args:?} succeeded");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn a_file_that_is_not_mcap_says_so() {
    let dir = temp_dir("notmcap");
    let p = dir.join("notes.mcap");
    std::fs::write(&p, "robot = 'sim'\nthis is a text file\n").unwrap();
    let e = read_recording(&p).unwrap_err();
    assert!(matches!(e, RecorderError::NotMcap { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("not an MCAP file") && msg.contains("notes.mcap"),
        "{msg}"
    );
    assert!(replay_file(&p)
        .unwrap_err()
        .to_string()
        .contains("not an MCAP file"));
    let r = report(&ReportOptions::new(&p, dir.join("out"))).unwrap_err();
    assert!(r.to_string().contains("not an MCAP file"), "{r}");
    for cmd in [
        &["info"][..],
        &["replay", "--wait", "0"],
        &["report", "--out", "/tmp/x"],
    ] {
        let err = cli_error(cmd, &p);
        assert!(err.contains("not an MCAP file"), "{cmd:?}: {err}");
    }
}

#[test]
fn an_empty_file_says_so() {
    let dir = temp_dir("empty");
    let p = dir.join("empty.mcap");
    std::fs::write(&p, b"").unwrap();
    let e = read_recording(&p).unwrap_err();
    assert!(matches!(e, RecorderError::Empty { .. }), "{e}");
    assert!(e.to_string().contains("empty"), "{e}");
    assert!(replay_file(&p).unwrap_err().to_string().contains("empty"));
    assert!(cli_error(&["info"], &p).contains("empty"));
    // a missing file names the file
    let e = read_recording(&dir.join("missing.mcap"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing.mcap"), "{e}");
    // only the magic: the recorder died before writing anything else
    std::fs::write(&p, &mcap::MAGIC[..5]).unwrap();
    let e = read_recording(&p).unwrap_err().to_string();
    assert!(e.contains("part of the MCAP magic"), "{e}");
    // a valid MCAP header and nothing else holds no messages: replay says so
    write_mcap(
        &p,
        "footfall/sim/plan",
        Some((PlanMsg::TYPE_NAME, "ros2msg", PlanMsg::SCHEMA)),
        b"",
    );
    let bytes = std::fs::read(&p).unwrap();
    std::fs::write(&p, &bytes[..8 + 9 + 4 + 4]).unwrap();
    // cut inside the header record: an unfinished file, which reads as one (no messages, not
    // complete, the truncation named), not an error
    let rec = read_recording(&p).unwrap();
    assert!(
        rec.messages.is_empty() && !rec.complete,
        "{}",
        rec.describe()
    );
    assert!(
        rec.truncation
            .as_deref()
            .is_some_and(|t| t.contains("ends inside")),
        "{:?}",
        rec.truncation
    );
    let e = replay_file(&p).unwrap_err().to_string();
    assert!(e.contains("holds no messages"), "{e}");
}

#[test]
fn an_unknown_schema_is_named() {
    let dir = temp_dir("schema");
    let p = dir.join("other.mcap");
    // another project's type on footfall's plan key
    write_mcap(
        &p,
        "footfall/sim/plan",
        Some((
            "geometry_msgs/msg/Point",
            "ros2msg",
            "float64 x\nfloat64 y\nfloat64 z\n",
        )),
        &[0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0],
    );
    let rec = read_recording(&p).unwrap();
    assert_eq!(rec.messages.len(), 1);
    let e = replay_file(&p).unwrap_err();
    assert!(matches!(e, RecorderError::UnknownSchema { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("geometry_msgs/msg/Point") && msg.contains("footfall/sim/plan"),
        "{msg}"
    );
    let r = report(&ReportOptions::new(&p, dir.join("out")))
        .unwrap_err()
        .to_string();
    assert!(r.contains("geometry_msgs/msg/Point"), "{r}");
    assert!(cli_error(&["replay", "--wait", "0"], &p).contains("unknown schema"));

    // a protobuf schema, and footfall's type with an edited definition
    write_mcap(
        &p,
        "footfall/sim/plan",
        Some(("footfall.Plan", "protobuf", "")),
        b"x",
    );
    assert!(replay_file(&p)
        .unwrap_err()
        .to_string()
        .contains("protobuf"));
    let edited = PlanMsg::SCHEMA.replace("float64 cost", "float32 cost");
    write_mcap(
        &p,
        "footfall/sim/plan",
        Some((PlanMsg::TYPE_NAME, "ros2msg", &edited)),
        b"x",
    );
    let e = replay_file(&p).unwrap_err().to_string();
    assert!(e.contains("differs from this footfall's definition"), "{e}");
    // the right type on the wrong key
    write_mcap(
        &p,
        "footfall/sim/plan",
        Some((Impact::TYPE_NAME, "ros2msg", Impact::SCHEMA)),
        b"x",
    );
    let e = replay_file(&p).unwrap_err().to_string();
    assert!(e.contains("Impact") && e.contains("PlanMsg"), "{e}");
    // footfall's key without any schema
    write_mcap(&p, "footfall/sim/plan", None, b"x");
    assert!(replay_file(&p)
        .unwrap_err()
        .to_string()
        .contains("no schema"));
}

#[test]
fn a_damaged_chunk_is_an_error_not_garbage() {
    let dir = temp_dir("crc");
    let p = dir.join("flipped.mcap");
    let m = PlannerStatus {
        status: "converged".into(),
        ..Default::default()
    };
    write_mcap(
        &p,
        "footfall/sim/planner/status",
        Some((PlannerStatus::TYPE_NAME, "ros2msg", PlannerStatus::SCHEMA)),
        &encode(&m),
    );
    let mut bytes = std::fs::read(&p).unwrap();
    // flip a byte inside the (only) chunk's compressed data
    let at = bytes.windows(4).position(|w| w == b"zstd").unwrap() + 12;
    bytes[at] ^= 0xff;
    std::fs::write(&p, &bytes).unwrap();
    let e = read_recording(&p).unwrap_err();
    assert!(matches!(e, RecorderError::Corrupt { .. }), "{e}");
}
