//! Plots and summary from a recorded walk.

mod common;

use std::process::Command;

use common::*;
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
    assert_eq!(s.files.len(), 11);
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
    assert_eq!(s.files.len(), 11);
    assert!(dir.join("r/walk.png").is_file() && dir.join("r/walk.svg").is_file());
    assert!(s.text.contains("steps (impacts): 0"), "{}", s.text);
}
