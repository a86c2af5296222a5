//! The HEBI binding against the real libhebi (fetched from the hebi-py wheel by
//! `tools/libhebi.sh`) and its imitation group, which mirrors the latest command into feedback.

use std::time::Duration;

use footfall_bridge::{HebiError, JointCommand, JointConfig, ModuleCommand};

mod common;
use common::hebi;

/// Sends `command`, then reads the imitation group's feedback for it.
fn round_trip(
    group: &footfall_bridge::Group,
    command: &footfall_bridge::GroupCommand,
) -> footfall_bridge::GroupFeedback {
    let mut feedback = group.feedback();
    group.send(command).unwrap();
    group.request_feedback().unwrap();
    assert!(
        group
            .next_feedback(&mut feedback, Duration::from_millis(100))
            .unwrap(),
        "no feedback"
    );
    feedback
}

#[test]
fn the_real_libhebi_loads_as_version_2() {
    let hebi = hebi();
    assert_eq!(hebi.version().0, 2, "{hebi:?}");
}

#[test]
fn every_field_commanded_comes_back_in_the_imitation_groups_feedback() {
    let hebi = hebi();
    let group = hebi.imitation_group(4).unwrap();
    assert_eq!(group.size(), 4);
    let mut command = hebi.command(4);
    let sent: Vec<ModuleCommand> = (0..4)
        .map(|i| ModuleCommand {
            position: Some(0.3 * i as f64 - 0.7 + if i == 3 { 20.0 } else { 0.0 }),
            velocity: Some(0.5 - i as f32),
            effort: Some(-2.0 + 1.5 * i as f32),
            ..Default::default()
        })
        .collect();
    for (i, c) in sent.iter().enumerate() {
        command.set(i, c).unwrap();
    }
    let feedback = round_trip(&group, &command);
    for (i, c) in sent.iter().enumerate() {
        let f = feedback.module(i).unwrap();
        let p = f.position.expect("position in feedback");
        assert!(
            (p - c.position.unwrap()).abs() < 1e-5,
            "module {i}: position {p} for {c:?}"
        );
        assert_eq!(f.velocity, c.velocity, "module {i}");
        assert_eq!(f.effort, c.effort, "module {i}");
        assert_eq!(
            f.voltage,
            Some(24.0),
            "module {i}: the imitation group reports 24 V"
        );
    }
    assert!(feedback.module(4).is_none());
}

#[test]
fn a_field_left_out_of_the_next_command_is_unset_in_the_next_feedback() {
    let hebi = hebi();
    let group = hebi.imitation_group(1).unwrap();
    let mut command = hebi.command(1);
    let full = ModuleCommand {
        position: Some(1.0),
        velocity: Some(2.0),
        effort: Some(3.0),
        ..Default::default()
    };
    command.set(0, &full).unwrap();
    assert!(round_trip(&group, &command)
        .module(0)
        .unwrap()
        .effort
        .is_some());
    command
        .set(
            0,
            &ModuleCommand {
                position: Some(1.5),
                ..Default::default()
            },
        )
        .unwrap();
    let f = round_trip(&group, &command).module(0).unwrap();
    assert!((f.position.unwrap() - 1.5).abs() < 1e-6);
    assert_eq!((f.velocity, f.effort), (None, None), "{f:?}");
    command.clear();
    let f = round_trip(&group, &command).module(0).unwrap();
    assert_eq!(f.position, None, "after clear(): {f:?}");
}

#[test]
fn command_lifetime_and_feedback_frequency_are_set_and_read_back() {
    let hebi = hebi();
    let group = hebi.imitation_group(2).unwrap();
    group
        .set_command_lifetime(Duration::from_millis(50))
        .unwrap();
    assert_eq!(group.command_lifetime_ms(), 50);
    group.set_feedback_frequency_hz(1000.0).unwrap();
    assert_eq!(group.feedback_frequency_hz(), 1000.0);
    let err = group
        .set_command_lifetime(Duration::from_secs(10))
        .unwrap_err();
    assert!(err.to_string().contains("10000 ms"), "{err}");
    assert_eq!(
        group.command_lifetime_ms(),
        50,
        "a refused lifetime leaves the old one"
    );
}

#[test]
fn mismatched_sizes_and_empty_groups_are_clear_errors() {
    let hebi = hebi();
    assert!(matches!(
        hebi.imitation_group(0),
        Err(HebiError::Argument(_))
    ));
    let group = hebi.imitation_group(2).unwrap();
    let err = group.send(&hebi.command(3)).unwrap_err();
    assert!(
        err.to_string().contains("3 modules used with a group of 2"),
        "{err}"
    );
    let mut c = hebi.command(2);
    assert!(c.set(2, &ModuleCommand::default()).is_err());
}

#[test]
fn absent_modules_are_named_after_the_lookup_times_out() {
    let hebi = hebi();
    let err = hebi
        .group_from_names(
            &["footfall-test"],
            &["left_hip", "right_knee"],
            Duration::from_millis(300),
        )
        .err()
        .expect("no HEBI modules on the test machine");
    let msg = err.to_string();
    assert!(
        msg.contains("footfall-test/left_hip") && msg.contains("footfall-test/right_knee"),
        "{msg}"
    );
    assert!(msg.contains("300 ms"), "{msg}");
    assert!(hebi
        .group_from_names(&["a", "b"], &["x", "y", "z"], Duration::ZERO)
        .is_err());
}

#[test]
fn joint_mapping_is_applied_once_between_command_and_feedback() {
    // A joint mounted reversed, with a 1.5:1 reduction and an offset zero: command in joint
    // space, send through the imitation group, read back in joint space.
    let joint = JointConfig {
        module: "left_knee".into(),
        sign: -1.0,
        zero_offset_rad: 0.25,
        gear: 1.5,
        position_limits_rad: [-0.2, 1.8],
        effort_limit_nm: Some(10.0),
        actuator: None,
    };
    joint.check("left_knee").unwrap();
    let hebi = hebi();
    let group = hebi.imitation_group(1).unwrap();
    let mut command = hebi.command(1);
    for (q, v, t) in [(0.6, 0.4, 2.0), (1.7, -1.0, -9.5)] {
        let a = joint.to_actuator(&JointCommand {
            position: Some(q),
            velocity: Some(v),
            effort: Some(t),
        });
        assert!(!a.clamped);
        let expect_theta = -1.5 * q + 0.25;
        assert!((a.position.unwrap() - expect_theta).abs() < 1e-12);
        command
            .set(
                0,
                &ModuleCommand {
                    position: a.position,
                    velocity: a.velocity.map(|v| v as f32),
                    effort: a.effort.map(|t| t as f32),
                    ..Default::default()
                },
            )
            .unwrap();
        let f = round_trip(&group, &command).module(0).unwrap();
        let r = joint.from_actuator(
            f.position.unwrap(),
            f.velocity.unwrap() as f64,
            f.effort.unwrap() as f64,
        );
        assert!((r.position - q).abs() < 1e-5, "{r:?} for q {q}");
        assert!((r.velocity - v).abs() < 1e-5, "{r:?} for v {v}");
        assert!((r.effort - t).abs() < 1e-5, "{r:?} for t {t}");
    }
}

#[test]
fn commands_beyond_the_limits_are_clamped_before_they_are_sent() {
    let joint = JointConfig {
        module: "right_hip".into(),
        sign: 1.0,
        zero_offset_rad: 0.0,
        gear: 1.0,
        position_limits_rad: [-1.0, 1.0],
        effort_limit_nm: Some(5.0),
        actuator: None,
    };
    let hebi = hebi();
    let group = hebi.imitation_group(1).unwrap();
    let mut command = hebi.command(1);
    let a = joint.to_actuator(&JointCommand {
        position: Some(2.5),
        velocity: None,
        effort: Some(-40.0),
    });
    assert!(a.clamped);
    command
        .set(
            0,
            &ModuleCommand {
                position: a.position,
                effort: a.effort.map(|t| t as f32),
                ..Default::default()
            },
        )
        .unwrap();
    let f = round_trip(&group, &command).module(0).unwrap();
    assert!((f.position.unwrap() - 1.0).abs() < 1e-6, "{f:?}");
    assert_eq!(f.effort, Some(-5.0));
    let nan = joint.to_actuator(&JointCommand {
        position: Some(f64::NAN),
        velocity: None,
        effort: None,
    });
    assert!(
        nan.clamped && nan.position.is_none(),
        "a NaN is never sent: {nan:?}"
    );
}

#[test]
fn io_pins_are_addressed_by_bank_and_pin_and_unreported_ones_read_none() {
    let hebi = hebi();
    let group = hebi.imitation_group(2).unwrap();
    let mut command = hebi.command(2);
    command
        .set(
            0,
            &ModuleCommand {
                effort: Some(0.0),
                ..Default::default()
            },
        )
        .unwrap();
    let feedback = round_trip(&group, &command);
    // The imitation group mirrors no IO: every pin is unreported, never a stale value.
    for bank in ['a', 'b', 'f'] {
        assert_eq!(feedback.io_pin(1, bank, 1).unwrap(), None, "bank {bank}");
    }
    for (module, bank, pin, says) in [
        (0, 'g', 1, "banks a-f"),
        (0, 'b', 0, "pins 1-"),
        (0, 'b', 99, "pins 1-"),
        (2, 'a', 1, "2 modules"),
    ] {
        let err = feedback.io_pin(module, bank, pin).unwrap_err().to_string();
        assert!(err.contains(says), "{module} {bank} {pin}: {err}");
    }
}
