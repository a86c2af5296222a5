//! Plots and summary from a recorded walk.

mod common;

use std::process::Command;

use common::*;
use footfall_msgs::Message as _;
use footfall_recorder::*;

#[test]
fn a_recorded_walk_gives_every_figure_and_a_summary() {
    let robot = robot("rep");
    let dir = temp_dir("rep");
    let file = dir.join("walk.mcap");
    let (rec, port) = start_recorder(&robot, &file);
    let node = publisher_node(&robot, port, "recorder");
    // impacts at 0.35 s, 1.05 s, 1.75 s: steps 1, 2, 3
    let sent = publish_walk(&node, 2.0, 20);
    wait_for(sent.total() as u64, || rec.report().received);
    rec.stop().unwrap();
    let terrain = dir.join("box.toml");
    std::fs::write(
        &terrain,
        "name = 'step up'\nprofile = [[-1.0, 0.0], [1.5, 0.0], [1.5, 0.06], [3.0, 0.06]]\n",
    )
    .unwrap();

    let mut o = ReportOptions::new(&file, dir.join("report"));
    o.terrain = Some(terrain.clone());
    o.animate = true;
    let s = report(&o).unwrap();
    assert_eq!(s.robot, robot);
    assert_eq!(
        s.steps.iter().map(|r| r.step).collect::<Vec<_>>(),
        vec![1, 2, 3]
    );
    // step 1 has no plan yet; steps 2 and 3 were planned at the impact before
    assert_eq!(s.steps[0].planned_foothold, None);
    for r in &s.steps[1..] {
        let e = r.error.unwrap();
        assert!((e - foothold_error(r.step)).abs() < 1e-12, "{r:?}");
        assert!((r.planned_foothold.unwrap() - r.step as f64 * STEP).abs() < 1e-12);
        assert!(r.energy_truth.is_some() && r.energy_estimate.is_some());
        assert!((r.energy_planned.unwrap() - (140.0 + 0.1 * r.step as f64)).abs() < 1e-9);
        // the curve of capture where the plan says the energy method placed the touchdown
        let placed_by_energy_method = r.step % 2 == 0;
        assert_eq!(
            r.energy_capture
                .map(|e| (e - (139.5 + 0.1 * r.step as f64)).abs() < 1e-9),
            placed_by_energy_method.then_some(true),
            "{r:?}"
        );
    }
    assert_eq!(
        s.capture_note,
        "curve of capture at the 1 step the energy method placed"
    );
    assert!((s.max_abs_error.unwrap() - 0.01).abs() < 1e-12);
    // solve times 40, 50, 60 ms against a 45 ms deadline
    assert_eq!(s.deadline_misses, 2);
    // map cells left of the face are 1 mm high, the truth 0: RMS over 50 cells, 30 of them off
    let rms = (30.0 * 1e-6 / 50.0f64).sqrt();
    assert!(
        (s.map_rms_error.unwrap() - rms).abs() < 1e-9,
        "{:?}",
        s.map_rms_error
    );

    for name in [
        "walk",
        "terrain",
        "energy",
        "position_error",
        "planning_time",
    ] {
        let png = std::fs::read(dir.join("report").join(format!("{name}.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{name}");
        assert!(png.len() > 10_000, "{name}.png is {} bytes", png.len());
        let svg = std::fs::read_to_string(dir.join("report").join(format!("{name}.svg"))).unwrap();
        assert!(svg.contains("<svg") && svg.contains("<text"), "{name}");
    }
    let walk_svg = std::fs::read_to_string(dir.join("report/walk.svg")).unwrap();
    assert!(walk_svg.contains(&s.capture_note), "panel (c) names it");
    assert!(walk_svg.contains("curve of capture: least energy over the new foot"));
    let text = std::fs::read_to_string(dir.join("report/summary.txt")).unwrap();
    assert!(text.contains("deadline misses: 2"), "{text}");
    assert!(text.contains("max 10.0000 mm over 2 steps"), "{text}");
    // the synthetic walk's feedback carries 3 efforts, not a 5-link's: the actuators figure is
    // drawn empty, saying why, and the summary has no joint table
    assert!(s.actuators.is_none());
    assert!(s.actuator_note.contains("3 efforts"), "{}", s.actuator_note);
    assert!(
        text.contains("actuators: robot/feedback carries 3 efforts"),
        "{text}"
    );
    let svg = std::fs::read_to_string(dir.join("report/actuators.svg")).unwrap();
    assert!(
        svg.contains("3 efforts, not the 5-link"),
        "the empty figure says why"
    );
    assert_eq!(s.files.len(), 13);
    // the synthetic walk's 3 link angles are not a compass gait's 2: no robot drawn, and the
    // walk says why instead of panicking
    assert!(s.poses.is_empty());
    assert!(
        s.pose_notes.iter().any(|n| n.contains("link angles")),
        "{:?}",
        s.pose_notes
    );
    assert!(
        text.contains("walk: the robot drawn at 0 touchdowns"),
        "{text}"
    );
    let a = s.animation.as_deref().unwrap_or_default();
    assert!(
        a.starts_with("walk.gif not written: no sample draws"),
        "{a}"
    );

    // the command line writes the same
    let out = Command::new(env!("CARGO_BIN_EXE_footfall-recorder"))
        .arg("report")
        .arg(&file)
        .arg("--out")
        .arg(dir.join("cli"))
        .arg("--terrain")
        .arg(&terrain)
        .arg("--animate")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("cli/summary.txt")).unwrap(),
        text
    );
}

#[test]
fn a_recording_without_a_walk_still_gets_its_figures() {
    let robot = robot("rep0");
    let dir = temp_dir("rep0");
    let file = dir.join("idle.mcap");
    let (rec, port) = start_recorder(&robot, &file);
    let node = publisher_node(&robot, port, "recorder");
    // 0.2 s: feedback, state, scans, but no step yet
    let sent = publish_walk(&node, 0.2, 1);
    wait_for(sent.total() as u64, || rec.report().received);
    rec.stop().unwrap();
    let s = report(&ReportOptions::new(&file, dir.join("r"))).unwrap();
    assert!(s.steps.is_empty());
    assert_eq!(s.files.len(), 13);
    assert!(dir.join("r/actuators.png").is_file() && s.actuators.is_none());
    assert!(dir.join("r/walk.png").is_file() && dir.join("r/walk.svg").is_file());
    assert!(s.text.contains("steps (impacts): 0"), "{}", s.text);
}

/// The 5-link's joint torques at tick `i` of [`write_five_link_walk`]: stance knee 3 N·m but
/// 8 at tick 500 (above an X8-3's 7) and 6.9 over ticks 600-609 (within 2 % of it); stance hip
/// 6.9 over ticks 100-119 (within 2 % of an X5-4's 7); swing hip 2; swing knee -1. τ\[0\], the
/// stance foot's pin, 0.4 (no actuator: not counted).
fn joint_torques(i: u64) -> [f64; 5] {
    let knee = match i {
        500 => 8.0,
        600..=609 => 6.9,
        _ => 3.0,
    };
    let hip = if (100..120).contains(&i) { 6.9 } else { 1.0 };
    [0.4, knee, hip, 2.0, -1.0]
}

/// The joint rates at tick `i`: 1, -2, 0.5 and 4 rad/s, the swing knee 9 at tick 700 (above an
/// X8-3's 8.796).
fn joint_rates(i: u64) -> [f64; 4] {
    [1.0, -2.0, 0.5, if i == 700 { 9.0 } else { 4.0 }]
}

/// 1 s of a 5-link's robot/feedback at 1 kHz as the bridge publishes it: the efforts are the
/// generalized forces Q_b = τ_b − τ_{b+1} in absolute link coordinates, the velocities the
/// absolute link rates.
fn write_five_link_walk(path: &std::path::Path, robot: &str) {
    let f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = mcap::WriteOptions::new().create(f).unwrap();
    let schema = w
        .add_schema(
            footfall_msgs::Feedback::TYPE_NAME,
            footfall_msgs::SCHEMA_ENCODING,
            footfall_msgs::Feedback::SCHEMA.as_bytes(),
        )
        .unwrap();
    let ch = w
        .add_channel(
            schema,
            &footfall_msgs::Topic::Feedback.key(robot),
            footfall_msgs::MESSAGE_ENCODING,
            &Default::default(),
        )
        .unwrap();
    for i in 0..1000u64 {
        let tau = joint_torques(i);
        let q: Vec<f64> = (0..5)
            .map(|b| tau[b] - tau.get(b + 1).copied().unwrap_or(0.0))
            .collect();
        let mut dphi = vec![0.3];
        for r in joint_rates(i) {
            dphi.push(dphi.last().unwrap() + r);
        }
        let mut fb = footfall_msgs::Feedback {
            position: vec![0.1; 5],
            velocity: dphi,
            effort: q,
            contact: [true, false],
            ..Default::default()
        };
        let t = 2_000_000_000 + i * 1_000_000;
        fb.header = footfall_msgs::Header {
            stamp_ns: t,
            seq: i,
            source: "bridge".into(),
        };
        let header = mcap::records::MessageHeader {
            channel_id: ch,
            sequence: i as u32,
            log_time: t,
            publish_time: t,
        };
        w.write_to_known_channel(&header, &footfall_msgs::encode(&fb))
            .unwrap();
    }
    w.finish().unwrap();
}

#[test]
fn a_5_link_recording_draws_its_joints_against_their_actuators() {
    let robot = "five";
    let dir = temp_dir("rep5");
    let file = dir.join("walk.mcap");
    write_five_link_walk(&file, robot);

    let s = report(&ReportOptions::new(&file, dir.join("report"))).unwrap();
    let a = s.actuators.as_ref().expect("a 5-link's actuators");
    assert_eq!(a.ticks, 1000);
    let row = |name: &str| a.joints.iter().find(|j| j.joint == name).unwrap();
    let knee = row("stance_knee");
    assert_eq!(knee.actuator, "X8-3");
    assert_eq!(knee.peak_torque_limit_nm, 7.0);
    // the 8 N·m tick is above the peak; it and the ten at 6.9 are within 2 % of it or above
    assert_eq!(knee.ticks_above_peak, 1);
    assert_eq!(knee.ticks_near_peak, 11);
    assert!((knee.fraction_near_peak - 0.011).abs() < 1e-12);
    assert!((knee.max_abs_torque_nm - 8.0).abs() < 1e-9);
    assert!((knee.max_abs_rate_rad_s.unwrap() - 1.0).abs() < 1e-9);
    let hip = row("stance_hip");
    assert_eq!(hip.actuator, "X5-4");
    assert_eq!((hip.ticks_near_peak, hip.ticks_above_peak), (20, 0));
    assert!((hip.max_abs_rate_rad_s.unwrap() - 2.0).abs() < 1e-9);
    let swing_hip = row("swing_hip");
    assert_eq!(
        (swing_hip.ticks_near_peak, swing_hip.ticks_above_peak),
        (0, 0)
    );
    assert!((swing_hip.max_abs_torque_nm - 2.0).abs() < 1e-9);
    let swing_knee = row("swing_knee");
    assert!((swing_knee.max_abs_rate_rad_s.unwrap() - 9.0).abs() < 1e-9);
    assert_eq!(swing_knee.ticks_above_top_speed, 1);
    assert!((swing_knee.max_abs_torque_nm - 1.0).abs() < 1e-9);

    // the figure, beside the others and listed with them
    let out = dir.join("report");
    for ext in ["svg", "png"] {
        assert!(
            s.files.contains(&out.join(format!("actuators.{ext}"))),
            "{:?}",
            s.files
        );
    }
    assert_eq!(s.files.len(), 13);
    let png = std::fs::read(out.join("actuators.png")).unwrap();
    assert_eq!(footfall_plot::png_size(&png), Some((1600, 1500)));
    let svg = std::fs::read_to_string(out.join("actuators.svg")).unwrap();
    for title in [
        "stance_knee X8-3: torque vs ±7 N·m peak; 1.1 % of ticks within 2 % of it",
        "stance_hip X5-4: torque vs ±7 N·m peak; 2.0 % of ticks within 2 % of it",
        "swing_hip X5-4: rate vs ±3.351 rad/s top speed; 0.0 % of ticks near peak torque",
        "swing_knee X8-3: rate vs ±8.796 rad/s top speed",
    ] {
        assert!(svg.contains(title), "no panel {title:?}");
    }

    // the summary's table, in summary.txt and in the command line's --json
    let text = std::fs::read_to_string(out.join("summary.txt")).unwrap();
    assert!(
        text.contains("actuators: 1000 robot/feedback ticks of the 5-link"),
        "{text}"
    );
    let knee_line = text
        .lines()
        .find(|l| l.trim_start().starts_with("stance_knee"))
        .unwrap_or_else(|| panic!("no stance_knee row: {text}"));
    let cols: Vec<&str> = knee_line.split_whitespace().collect();
    assert_eq!(
        cols,
        [
            "stance_knee",
            "X8-3",
            "7.000",
            "8.000",
            "8.796",
            "1.000",
            "11",
            "0.0110",
            "1",
            "11",
            "0"
        ],
        "{knee_line}"
    );
    let cli = Command::new(env!("CARGO_BIN_EXE_footfall-recorder"))
        .arg("report")
        .arg(&file)
        .arg("--out")
        .arg(dir.join("cli"))
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        cli.status.success(),
        "{}",
        String::from_utf8_lossy(&cli.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&cli.stdout).unwrap();
    let joints = &json["actuators"]["joints"];
    assert_eq!(joints[0]["joint"], "stance_knee");
    assert_eq!(joints[0]["ticks_above_peak"], 1);
    assert_eq!(joints[0]["ticks_near_peak"], 11);
    assert_eq!(joints[1]["ticks_near_peak"], 20);
    assert_eq!(joints[3]["ticks_above_top_speed"], 1);
    let _ = std::fs::remove_dir_all(&dir);
}
