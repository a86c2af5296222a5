//! The hardware the control loop runs over: what it reads each tick and what it commands.
//! [`HebiHardware`] is the robot's four HEBI modules (or HEBI's imitation group standing in
//! for them); the simulated robot is the third ([`SimHardware`](crate::sim_hardware::SimHardware)).

use std::time::{Duration, Instant};

use crate::config::{BridgeConfig, KneeControl};
use footfall_controller::{Measurement, Touchdown};
use footfall_model::{FullState, PositionLoops};

use crate::five_link::{
    joints_of, leg_efforts, leg_targets, BodyReading, Leg, LegEfforts, LegReading, LegTargets,
};
use crate::hebi::{Group, GroupCommand, GroupFeedback, Hebi, HebiError, ModuleCommand};
use crate::joints::{JointCommand, JointReading};

/// What a hardware read or write can fail with.
#[derive(Debug, thiserror::Error)]
pub enum HardwareError {
    #[error(transparent)]
    Hebi(#[from] HebiError),
    /// The hardware answered but a sensor the controller needs was missing or not finite.
    #[error("bad reading: {0}")]
    BadReading(String),
    /// The robot can go on no longer (the simulated walker fell or stands).
    #[error("{0}")]
    Ended(String),
}

/// What a reading brought besides the measurement.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Event {
    /// An ordinary control tick.
    Tick,
    /// The swing foot touched down: the loop lets the controller choose the step's controls
    /// ([`Controller::touchdown`](footfall_controller::Controller::touchdown)) and hands them to
    /// [`Hardware::touchdown`].
    Touchdown,
}

/// The interface the control loop drives, in the model's coordinates: the hardware turns its
/// sensors into the controller's [`Measurement`] and the controller's generalized forces into
/// actuator commands, so the loop is the same for every model and every robot.
pub trait Hardware {
    /// The next reading into `m`, waiting at most `timeout`: `Ok(None)` if none came in time.
    fn read(
        &mut self,
        timeout: Duration,
        m: &mut Measurement,
    ) -> Result<Option<Event>, HardwareError>;
    /// After an [`Event::Touchdown`]: what the controller chose for the step (a simulated robot
    /// applies its impact map with `touchdown.u`; a real one relabels its legs).
    fn touchdown(&mut self, touchdown: &Touchdown) -> Result<(), HardwareError>;
    /// Commands the generalized forces `force` (one per dynamic link, the controller's output),
    /// clamped to the actuators' limits; returns whether any was clamped. `loops` are the
    /// joints whose part of `force` is a position loop, with their references
    /// ([`Controller::position_loops`](footfall_controller::Controller::position_loops)): an
    /// actuator that closes such a loop itself takes the reference instead of the torque.
    fn send(&mut self, force: &[f64], loops: &PositionLoops) -> Result<bool, HardwareError>;
    /// Commands zero effort on every actuator: the last command before the process exits (the
    /// modules' command lifetime then lapses).
    fn stop(&mut self) -> Result<(), HardwareError>;
    /// Why the controller's estimate `q` is no state this robot can be in (a joint far outside
    /// its limits, turning implausibly fast), if it is not; the loop then ends. Default: any
    /// finite estimate will do.
    fn check_estimate(&self, _q: &FullState<f64>) -> Option<String> {
        None
    }
}

/// The robot's four HEBI modules, in the order left hip, left knee, right hip, right knee.
pub struct HebiHardware {
    config: BridgeConfig,
    group: Group,
    command: GroupCommand,
    feedback: GroupFeedback,
    imu: usize,
    contacts: [usize; 2],
    /// The robot clock's zero: the first reading (the controller starts at t = 0).
    start: Option<Instant>,
    stance: Leg,
    /// Robot time of the last touchdown (or of the start), s.
    last_touchdown: f64,
    /// A swing-foot contact earlier than this into the step is switch bounce at lift-off, s.
    min_step_time: f64,
    /// HEBI's imitation group: no dynamics, and feedback only of what the latest command held.
    imitation: Option<Imitation>,
    /// Whether [`Hardware::check_estimate`] checks (not by default over the imitation group).
    check_estimates: bool,
}

/// What the imitation group cannot give and the bridge supplies, so that the same code runs:
/// joint positions (commands carry the fixed pose, which the group mirrors back), an upright
/// torso (the group reports no orientation) and the initial stance foot down (no IO pins).
struct Imitation {
    pose: [f64; 4],
}

impl HebiHardware {
    /// The modules named in `config`, found by the lookup within its timeout.
    pub fn connect(hebi: &Hebi, config: &BridgeConfig) -> Result<HebiHardware, HebiError> {
        let names = config.module_names();
        let group = hebi.group_from_names(
            &[config.family.as_str()],
            &names,
            Duration::from_millis(config.lookup_timeout_ms.into()),
        )?;
        HebiHardware::over(config, group, None)
    }

    /// HEBI's imitation group in place of the modules, standing still at the joint angles
    /// `pose` (left hip, left knee, right hip, right knee; joint convention, rad).
    pub fn imitation(
        hebi: &Hebi,
        config: &BridgeConfig,
        pose: [f64; 4],
    ) -> Result<HebiHardware, HebiError> {
        let group = hebi.imitation_group(4)?;
        HebiHardware::over(config, group, Some(Imitation { pose }))
    }

    fn over(
        config: &BridgeConfig,
        group: Group,
        imitation: Option<Imitation>,
    ) -> Result<HebiHardware, HebiError> {
        group.set_command_lifetime(Duration::from_millis(config.command_lifetime_ms.into()))?;
        group.set_feedback_frequency_hz(config.loop_hz as f32)?;
        let names = config.module_names();
        let index = |m: &str| {
            names
                .iter()
                .position(|n| *n == m)
                .expect("checked by the config")
        };
        Ok(HebiHardware {
            imu: index(&config.imu.module),
            contacts: [
                index(&config.contacts.left.module),
                index(&config.contacts.right.module),
            ],
            command: group.command(),
            feedback: group.feedback(),
            group,
            config: config.clone(),
            start: None,
            stance: config.initial_stance,
            last_touchdown: 0.0,
            min_step_time: 0.1,
            check_estimates: imitation.is_none(),
            imitation,
        })
    }

    /// Turns [`Hardware::check_estimate`] on or off. It is off over the imitation group: its
    /// robot stands still at the start pose while the controller starts from the gait's moving
    /// touchdown 0, so the estimate of joint rates runs far past any real robot's within a few
    /// ticks (the same would end a walk on modules held still: a standing start is not there yet).
    pub fn check_estimates(mut self, on: bool) -> HebiHardware {
        self.check_estimates = on;
        self
    }

    /// The group, to read its lifetime and feedback rate back.
    pub fn group(&self) -> &Group {
        &self.group
    }

    /// The group's feedback of the last reading, as the modules sent it (actuator space).
    pub fn feedback(&self) -> &GroupFeedback {
        &self.feedback
    }

    fn joint(&self, i: usize) -> Result<JointReading, HardwareError> {
        let (name, joint) = self.config.joints.in_order()[i];
        let f = self.feedback.module(i).expect("4 modules");
        let missing = |what: &str| {
            HardwareError::BadReading(format!("{name} ({}) reported no {what}", joint.module))
        };
        let p = f.position.ok_or_else(|| missing("position"))?;
        let v = f.velocity.map(f64::from).unwrap_or(0.0);
        let e = f.effort.map(f64::from).unwrap_or(0.0);
        let r = joint.from_actuator(p, v, e);
        if !(r.position.is_finite() && r.velocity.is_finite() && r.effort.is_finite()) {
            return Err(HardwareError::BadReading(format!(
                "{name}: non-finite {r:?}"
            )));
        }
        Ok(r)
    }

    fn contact(&self, leg: usize) -> Result<Option<bool>, HardwareError> {
        let pin = [&self.config.contacts.left, &self.config.contacts.right][leg];
        let value = self
            .feedback
            .io_pin(self.contacts[leg], pin.bank, pin.pin as usize)?;
        Ok(value.map(|v| (v != 0.0) == (pin.closed == 1)))
    }
}

impl HebiHardware {
    /// The next reading in the joint convention (see [`crate::five_link`]).
    pub fn read_body(&mut self, timeout: Duration) -> Result<Option<BodyReading>, HardwareError> {
        self.group.request_feedback()?;
        if !self.group.next_feedback(&mut self.feedback, timeout)? {
            return Ok(None);
        }
        let leg = |hip, knee| LegReading { hip, knee };
        let left = leg(self.joint(0)?, self.joint(1)?);
        let right = leg(self.joint(2)?, self.joint(3)?);
        let joints = [left.hip, left.knee, right.hip, right.knee];
        if let Some(why) = self.config.out_of_range(
            "read",
            &joints.map(|j| j.position),
            &joints.map(|j| j.velocity),
        ) {
            return Err(HardwareError::BadReading(why));
        }
        let imu = self.feedback.module(self.imu).expect("4 modules");
        let (torso_angle, torso_rate) = match (imu.orientation, imu.gyro, &self.imitation) {
            (Some(q), Some(g), _) => self.config.imu.torso(q, g),
            (None, _, Some(_)) => (0.0, 0.0),
            _ => {
                return Err(HardwareError::BadReading(format!(
                    "the IMU module {} reported no orientation or gyro",
                    self.config.imu.module
                )))
            }
        };
        let mut contact = [false; 2];
        for (i, c) in contact.iter_mut().enumerate() {
            *c = match (self.contact(i)?, &self.imitation) {
                (Some(v), _) => v,
                (None, Some(_)) => (i == 0) == (self.stance == Leg::Left),
                (None, None) => {
                    return Err(HardwareError::BadReading(format!(
                        "the {} foot contact pin was not reported",
                        ["left", "right"][i]
                    )))
                }
            };
        }
        Ok(Some(BodyReading {
            t: self.clock(),
            left,
            right,
            torso_angle,
            torso_rate,
            left_contact: contact[0],
            right_contact: contact[1],
        }))
    }

    /// Robot time, s: 0 at the first reading.
    fn clock(&mut self) -> f64 {
        self.start
            .get_or_insert_with(Instant::now)
            .elapsed()
            .as_secs_f64()
    }

    /// The leg in stance now.
    pub fn stance(&self) -> Leg {
        self.stance
    }

    /// Commands the joint efforts (left leg, right leg), clamped to the joints' limits.
    pub fn send_efforts(
        &mut self,
        left: LegEfforts,
        right: LegEfforts,
    ) -> Result<bool, HardwareError> {
        let none = LegTargets::default();
        self.send_joints((left, none), (right, none))
    }

    /// Commands each joint of the legs (left, right): a joint with a position target runs the
    /// module's position loop on it (angle and rate, no effort), any other its effort; all
    /// clamped to the joints' limits.
    pub fn send_joints(
        &mut self,
        left: (LegEfforts, LegTargets),
        right: (LegEfforts, LegTargets),
    ) -> Result<bool, HardwareError> {
        let joints = [
            (left.0.hip, left.1.hip),
            (left.0.knee, left.1.knee),
            (right.0.hip, right.1.hip),
            (right.0.knee, right.1.knee),
        ];
        let mut clamped = false;
        for (i, (_, joint)) in self.config.joints.in_order().into_iter().enumerate() {
            let (effort, target) = joints[i];
            let command = match target {
                Some(t) => JointCommand {
                    position: Some(t.angle),
                    velocity: Some(t.rate),
                    effort: None,
                },
                None => JointCommand {
                    effort: Some(effort),
                    position: self.imitation.as_ref().map(|im| im.pose[i]),
                    velocity: None,
                },
            };
            let a = joint.to_actuator(&command);
            clamped |= a.clamped;
            self.command.set(
                i,
                &ModuleCommand {
                    position: a.position,
                    velocity: a.velocity.map(|v| v as f32),
                    // a position loop's joint takes no effort; another always one (0 if NaN)
                    effort: target.is_none().then(|| a.effort.unwrap_or(0.0) as f32),
                    ..Default::default()
                },
            )?;
        }
        self.group.send(&self.command)?;
        Ok(clamped)
    }
}

impl Hardware for HebiHardware {
    fn read(
        &mut self,
        timeout: Duration,
        m: &mut Measurement,
    ) -> Result<Option<Event>, HardwareError> {
        let Some(body) = self.read_body(timeout)? else {
            return Ok(None);
        };
        if let Some(what) = body.non_finite() {
            return Err(HardwareError::BadReading(format!(
                "non-finite {what} at t = {:.3} s",
                body.t
            )));
        }
        body.measurement_into(self.stance, m);
        let swing_down = m.contact[1] && body.t - self.last_touchdown >= self.min_step_time;
        Ok(Some(if swing_down {
            Event::Touchdown
        } else {
            Event::Tick
        }))
    }

    fn touchdown(&mut self, _touchdown: &Touchdown) -> Result<(), HardwareError> {
        self.stance = self.stance.other();
        self.last_touchdown = self.clock();
        Ok(())
    }

    /// The hips take their efforts; the knees, under [`KneeControl::Position`], their position
    /// loops' references (the module closes the loop), else their efforts too.
    fn send(&mut self, force: &[f64], loops: &PositionLoops) -> Result<bool, HardwareError> {
        let force: &[f64; 5] = force.try_into().map_err(|_| {
            HardwareError::Hebi(HebiError::Argument(format!(
                "{} generalized forces for the 5-link's 5 links",
                force.len()
            )))
        })?;
        let (left, right) = leg_efforts(self.stance, force);
        let (mut lt, mut rt) = leg_targets(self.stance, loops);
        // the hips always take efforts (the torso and step PD laws with the plan's gains)
        lt.hip = None;
        rt.hip = None;
        if self.config.knee_control == KneeControl::Effort {
            lt.knee = None;
            rt.knee = None;
        }
        self.send_joints((left, lt), (right, rt))
    }

    fn stop(&mut self) -> Result<(), HardwareError> {
        let zero = LegEfforts {
            hip: 0.0,
            knee: 0.0,
        };
        self.send_efforts(zero, zero).map(|_| ())
    }

    /// Each joint of the estimate within its limits (widened by `range_margin_rad`) and below
    /// `max_joint_rate_rad_s`.
    fn check_estimate(&self, q: &FullState<f64>) -> Option<String> {
        if !self.check_estimates {
            return None;
        }
        let (angle, rate) = joints_of(q, self.stance);
        self.config.out_of_range("estimated", &angle, &rate)
    }
}
