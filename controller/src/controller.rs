//! The controller: the EKF estimate (with the odometry of the stance foot and the camera pose
//! estimated from it, [`Controller::sensor_pose_estimate`]), the step state machine (swing → touchdown → swing, and
//! the safe stop), the execution of the plan at every touchdown and the continuous controller
//! of the model between touchdowns.
//!
//! Timing contract with the robot (sim or bridge):
//! - every control tick calls [`Controller::tick`], and the robot holds the returned generalized
//!   force (model absolute coordinates of the dynamic links) until the next tick or touchdown;
//! - at the touchdown instant, before the impact, the robot calls [`Controller::touchdown`] and
//!   applies the impact with the returned controls u_n, then holds [`Touchdown::force`] (already
//!   in the new labelling) until the next tick.

use footfall_model::camera::{mount_pose, SensorPose};
use footfall_model::chain::Chain;
use footfall_model::models::{FullState, Walker};
use footfall_model::{AnyWalker, PositionLoop, PositionLoops, MAX_LINKS};
use serde::{Deserialize, Serialize};

use crate::capture::{capture_controls, catch_controls};
use crate::plan::{execute_step, last_step, step_of, validate_plan};
use crate::{ControllerConfig, ControllerError, Estimator, ExecutablePlan, GroundMap, Measurement};

/// What the controller is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Mode {
    /// Walking on the plan (or the nominal gait before the first plan).
    Walking,
    /// The capture step has been taken; the walker is settling into double support.
    SafeStop,
    /// Standing in double support, holding the pose. Terminal: a standing walker cannot start
    /// a gait again with these models.
    Stopped,
}

/// Where the controls of a touchdown came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum StepSource {
    /// The first step of a plan made for this touchdown.
    Plan,
    /// No fresh plan: a later step of the last plan.
    ContinuedPlan,
    /// No plan ever arrived: the gait's nominal controls.
    Nominal,
    /// No step to execute, or the planner is gone: the capture step of the safe stop.
    CaptureStep,
}

/// What a touchdown produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Touchdown {
    /// Touchdown index n (impact 0 is the state the controller started from).
    pub step: u64,
    /// The measured section state x_n: D of the estimated pre-impact state.
    pub x: Vec<f64>,
    /// The controls u_n for this impact and the swing after it.
    pub u: Vec<f64>,
    pub source: StepSource,
    /// The generalized force to hold from the impact to the next tick (new labelling).
    pub force: Vec<f64>,
}

/// The robot-side controller. See the module docs for the timing contract.
///
/// ```
/// use footfall_controller::{Controller, ControllerConfig, Mode};
/// use footfall_model::gait::starting_gait;
/// use footfall_model::models::{FullState, Walker};
/// use footfall_model::poincare::{step, Settings, StepData};
///
/// let s = Settings::default();
/// let (w, gait) = starting_gait(footfall_model::ModelKind::Cgw, 0.0524, &s).unwrap();
/// let mut d = StepData::new(&w);
/// step(&w, &mut d, &gait.x, &gait.u, None, &s).unwrap();
/// let c = Controller::new(w, ControllerConfig::default(), &d.q_plus, gait.u.clone());
/// assert_eq!((c.mode(), c.step_index()), (Mode::Walking, 0));
/// ```
#[derive(Debug, Clone)]
pub struct Controller {
    walker: AnyWalker,
    cfg: ControllerConfig,
    est: Estimator,
    k: usize,
    /// Controls of the current step.
    u: Vec<f64>,
    u_nominal: Vec<f64>,
    plan: Option<ExecutablePlan>,
    planner_alive: bool,
    mode: Mode,
    step: u64,
    t_step_start: f64,
    /// Time of validity of the estimate.
    t: f64,
    /// The force the robot holds since the last tick.
    force: Vec<f64>,
    /// Since when both feet have been in contact.
    both_since: Option<f64>,
    /// Joint angles held once stopped.
    hold: [f64; MAX_LINKS],
    rejected: u64,
    /// The newest terrain map, and the one there was when the held plan arrived.
    ground: Option<GroundMap>,
    plan_ground: Option<GroundMap>,
    /// Why a step of the last plan was not walked without a planner (the capture step instead).
    ground_stop: Option<String>,
    /// The newest touchdown the planner has answered (a plan, a kept plan or a stop made from
    /// it); `None` before its first answer.
    answered: Option<u64>,
}

impl Controller {
    /// A controller just after impact 0 (at `cfg.start_time`), with the post-impact state
    /// `q_plus` and the controls `u0` of the swing that follows. `u0` are also the nominal
    /// controls used until a plan arrives.
    ///
    /// # Panics
    /// If `u0` does not have the walker's n_u entries or `q_plus` is not a state of its chain.
    pub fn new(
        walker: AnyWalker,
        cfg: ControllerConfig,
        q_plus: &FullState<f64>,
        u0: Vec<f64>,
    ) -> Controller {
        assert_eq!(u0.len(), walker.nu(), "u0 must have n_u entries");
        assert_eq!(
            q_plus.n,
            walker.chain().dof(),
            "q_plus must match the chain"
        );
        let est = Estimator::new(&walker, &cfg, q_plus);
        let k = est.dynamic_links();
        let mut c = Controller {
            est,
            k,
            u: u0.clone(),
            u_nominal: u0,
            plan: None,
            planner_alive: true,
            mode: Mode::Walking,
            step: 0,
            t_step_start: cfg.start_time,
            t: cfg.start_time,
            force: vec![0.0; k],
            both_since: None,
            hold: [0.0; MAX_LINKS],
            rejected: 0,
            ground: None,
            plan_ground: None,
            ground_stop: None,
            answered: None,
            walker,
            cfg,
        };
        c.compute_force();
        c
    }

    /// Take a new plan after checking its sizes and numbers. A plan is refused when it is
    /// malformed, when it ends before the next touchdown, or when it starts before the plan
    /// already held (out-of-order delivery); the controller then keeps what it had.
    pub fn set_plan(&mut self, plan: ExecutablePlan) -> Result<(), ControllerError> {
        validate_plan(&plan, self.walker.nx(), self.walker.nu())?;
        let next = self.step + 1;
        if last_step(&plan) < next {
            return Err(ControllerError::Expired {
                last: last_step(&plan),
                next,
            });
        }
        if let Some(p) = &self.plan {
            if plan.first_step < p.first_step {
                return Err(ControllerError::OutOfOrder {
                    got: plan.first_step,
                    current: p.first_step,
                });
            }
        }
        // a plan for touchdown f is made from touchdown f - 1
        self.set_planner_answered(plan.first_step.saturating_sub(1));
        self.plan = Some(plan);
        self.plan_ground.clone_from(&self.ground);
        Ok(())
    }

    /// The planner answered touchdown `impact`: a plan, the previous plan kept, or its stop was
    /// made from it. At touchdown n a plan made from touchdown n - 1 or later is current; when
    /// the planner has not answered n - 1 (a late plan, a paused planner, a link down for less
    /// than zenoh's lease, so that it still looks alive), the step the controller takes from
    /// its older plan is checked against the map as while the planner is gone
    /// ([`Controller::set_planner_alive`]), once a map has arrived.
    pub fn set_planner_answered(&mut self, impact: u64) {
        self.answered = self.answered.max(Some(impact));
    }

    /// The newest terrain map (perception's), against which the steps of the last plan are
    /// checked while the planner is gone ([`crate::ground`]).
    pub fn set_ground(&mut self, map: GroundMap) {
        self.ground = Some(map);
    }

    /// Why the controller took its capture step instead of a step of the last plan while the
    /// planner was gone, if it did: where that step would have landed.
    pub fn ground_stop(&self) -> Option<&str> {
        self.ground_stop.as_deref()
    }

    /// Why the step of the held plan from touchdown `n` must not be walked without a planner:
    /// its foothold (the plan's touchdown `n + 1`) is not on mapped ground as the plan saw it.
    /// `None` also when the plan holds no step `n` (there is nothing to walk).
    fn stale_step_unsafe(&self, n: u64) -> Option<String> {
        let plan = self.plan.as_ref()?;
        step_of(plan, n)?;
        let Some(next) = step_of(plan, n + 1) else {
            return Some(format!(
                "the last plan ends at touchdown {n}: where its step lands is not known"
            ));
        };
        let Some(ground) = &self.ground else {
            return Some("no terrain map has arrived to check the step against".into());
        };
        let foothold = next.x[0] + next.x[1];
        ground
            .unsafe_foothold(
                foothold,
                self.cfg.foothold_half_width,
                self.plan_ground.as_ref(),
                self.cfg.ground_change_tolerance,
            )
            .map(|why| format!("step {n} of the last plan: {why}"))
    }

    /// The planner's stop: it found no plan that walks from touchdown `n` on (its message
    /// without steps, `first_step` = n). The held plan's steps from touchdown `n` on are
    /// dropped, so that the controller takes its capture step there (or at the next touchdown,
    /// if `n` has passed) instead of walking on steps the planner no longer finds walking on
    /// the terrain seen now. A stop older than the plan held (it starts before the held plan's
    /// first step: a plan made from a later touchdown arrived first) changes nothing; a plan for
    /// `n` or later that arrives afterwards is taken as usual. Returns whether steps were dropped.
    pub fn stop_at(&mut self, n: u64) -> bool {
        self.set_planner_answered(n.saturating_sub(1));
        let Some(plan) = &mut self.plan else {
            return false;
        };
        if n < plan.first_step {
            return false;
        }
        let keep = usize::try_from(n - plan.first_step).unwrap_or(usize::MAX);
        if keep >= plan.steps.len() {
            return false;
        }
        // an emptied plan stays held: without one the controller would walk the nominal gait
        plan.steps.truncate(keep);
        true
    }

    /// Whether the planner is up. While it is gone the controller walks on the steps it has
    /// whose footholds lie on mapped ground as the plan saw it ([`Controller::set_ground`]),
    /// then takes the capture step; when the planner is back before that, walking goes on with
    /// its plans. The same check holds while it is up but has not answered the previous
    /// touchdown ([`Controller::set_planner_answered`]).
    pub fn set_planner_alive(&mut self, alive: bool) {
        self.planner_alive = alive;
    }

    /// One control tick: predict the estimate to `m.t` under the force held since the last
    /// tick, correct it with `m`, watch the contacts, and write the force to hold until the next
    /// tick into `force` (k entries; any further entries are zeroed). Allocates nothing.
    pub fn tick(&mut self, m: &Measurement, force: &mut [f64]) {
        self.advance(m);
        self.watch_contacts(m);
        self.compute_force();
        let k = self.k.min(force.len());
        force[..k].copy_from_slice(&self.force[..k]);
        force[k..].iter_mut().for_each(|v| *v = 0.0);
    }

    /// The swing foot touched down at `m.t` (called before the impact is applied): estimate the
    /// pre-impact state, measure x_n, choose u_n (plan step, continued plan, nominal or capture
    /// step), map the estimate through the impact and start the next swing.
    pub fn touchdown(&mut self, m: &Measurement) -> Touchdown {
        self.advance(m);
        let n = self.step + 1;
        let mut x = vec![0.0; self.walker.nx()];
        self.walker.project(self.est.state(), &self.u, &mut x);
        // Without a planner, or without its answer to the previous touchdown, the step comes
        // from an older plan: walked only where the map shows the ground it lands on as the
        // plan saw it. With the planner up and no map ever (no perception: the planner plans
        // on its flat prior too) a late plan's steps are walked as they are.
        let current = self.answered.is_some_and(|a| a + 1 >= n);
        let check = !self.planner_alive || (!current && self.ground.is_some());
        let blocked = if check && self.mode == Mode::Walking {
            self.stale_step_unsafe(n)
        } else {
            None
        };
        let (u, source) = self.choose_controls(n, &x, blocked.is_some());
        if blocked.is_some() && self.ground_stop.is_none() {
            self.ground_stop = blocked;
        }
        self.est.impact(&self.walker, &u);
        self.step = n;
        self.t_step_start = self.t;
        self.u.copy_from_slice(&u);
        self.both_since = None;
        if source == StepSource::CaptureStep && self.mode == Mode::Walking {
            self.mode = Mode::SafeStop;
        }
        self.compute_force();
        Touchdown {
            step: n,
            x,
            u,
            source,
            force: self.force.clone(),
        }
    }

    /// u_n for touchdown `n` at the measured section state `x`.
    fn choose_controls(&self, n: u64, x: &[f64], blocked: bool) -> (Vec<f64>, StepSource) {
        if self.mode == Mode::Walking && !blocked {
            if let Some(plan) = &self.plan {
                let mut u = self.u_nominal.clone();
                if execute_step(plan, n, x, self.cfg.feedback_limit, &mut u)
                    && u.iter().all(|v| v.is_finite())
                {
                    let source = if plan.first_step == n {
                        StepSource::Plan
                    } else {
                        StepSource::ContinuedPlan
                    };
                    return (u, source);
                }
                if let Some(s) = step_of(plan, n) {
                    // a non-finite estimate: the step's own controls, clipped
                    let u =
                        s.u.iter()
                            .zip(plan.u_min.iter().zip(&plan.u_max))
                            .map(|(v, (lo, hi))| v.clamp(*lo, *hi))
                            .collect();
                    return (u, StepSource::ContinuedPlan);
                }
            } else if self.planner_alive {
                return (self.u_nominal.clone(), StepSource::Nominal);
            }
        }
        let mut u = capture_controls(
            &self.walker,
            self.est.state(),
            &self.u_nominal,
            &self.cfg.capture,
        );
        if self.mode == Mode::SafeStop {
            catch_controls(&self.walker, &self.cfg.capture, &mut u);
        }
        (u, StepSource::CaptureStep)
    }

    /// Predict to `m.t` and correct with `m`.
    fn advance(&mut self, m: &Measurement) {
        if m.t.is_finite() && m.t > self.t {
            self.est.predict(&self.walker, &self.force, m.t - self.t);
            self.t = m.t;
        }
        if !self.est.update(m) {
            self.rejected += 1;
        }
    }

    /// Both feet down for `standing_time` without a touchdown after the capture step: the walker
    /// stands. While walking, the swing foot of a straight-legged walker scuffs the ground
    /// mid-swing (the models ignore scuffs), so contact then says nothing about standing.
    fn watch_contacts(&mut self, m: &Measurement) {
        if self.mode != Mode::SafeStop {
            self.both_since = None;
            return;
        }
        if m.contact[0] && m.contact[1] {
            let since = *self.both_since.get_or_insert(self.t);
            if self.t - since >= self.cfg.standing_time {
                self.mode = Mode::Stopped;
                let q = self.est.state();
                let th = Chain::joint_angles(&q.phi[..self.k]);
                self.hold[..self.k].copy_from_slice(&th);
            }
        } else {
            self.both_since = None;
        }
    }

    /// The force to hold: the model's continuous controller while walking, a joint PD on the
    /// held pose once stopped. Zero if the estimate went non-finite.
    fn compute_force(&mut self) {
        let k = self.k;
        let q = *self.est.state();
        match self.mode {
            Mode::Walking | Mode::SafeStop => {
                let t = self.t - self.t_step_start;
                self.walker
                    .control_force(t, &q.phi[..k], &q.dphi[..k], &self.u, &mut self.force);
            }
            Mode::Stopped => {
                let mut tau = [0.0; MAX_LINKS];
                for i in 1..k {
                    let th = q.phi[i] - q.phi[i - 1];
                    let dth = q.dphi[i] - q.dphi[i - 1];
                    tau[i] = -self.cfg.hold_kp * (th - self.hold[i]) - self.cfg.hold_kd * dth;
                }
                self.force.iter_mut().for_each(|v| *v = 0.0);
                Chain::add_joint_torques(&tau[..k], &mut self.force);
            }
        }
        if self.force.iter().any(|v| !v.is_finite()) {
            self.force.iter_mut().for_each(|v| *v = 0.0);
        }
        // never command more than the actuators give: the law's envelope is smooth (within
        // a fraction of a milli-N·m of the limit), the hold PD has none
        self.walker
            .clamp_to_actuators(&mut self.force[..k], &q.dphi[..k]);
    }

    /// The joints the force of the last tick runs as position loops (see
    /// [`Walker::position_loops`]), with their references now: while walking (or stopping
    /// safely) the walker's, once stopped the hold pose's (the same joints, at their held angle,
    /// with the hold gains). A robot whose actuators close these loops (the 5-link's knees)
    /// sends the references in place of those joints' torques. Allocates nothing.
    pub fn position_loops(&self) -> PositionLoops {
        let loops = self
            .walker
            .position_loops(self.t - self.t_step_start, &self.u);
        match self.mode {
            Mode::Walking | Mode::SafeStop => loops,
            Mode::Stopped => {
                let mut held = [None; MAX_LINKS];
                for (i, l) in loops.iter().enumerate() {
                    if l.is_some() {
                        held[i] = Some(PositionLoop {
                            angle: self.hold[i],
                            rate: 0.0,
                            kp: self.cfg.hold_kp,
                            kd: self.cfg.hold_kd,
                        });
                    }
                }
                held
            }
        }
    }

    /// The state estimate (absolute angles and rates, base = the stance foot).
    pub fn estimate(&self) -> &FullState<f64> {
        self.est.state()
    }

    /// The estimated pose of the range camera: the shared mount geometry
    /// ([`footfall_model::camera::mount_pose`], which the simulated robot's truth also calls)
    /// at the filter's angle estimate on the odometry's stance foot
    /// ([`Estimator::odometry_foot`]). Its x is tied to the section state's x_stance (the
    /// control estimate's `base[0]` is the odometry's x), its z is the odometry's, not the
    /// terrain's. Between touchdowns it moves with the angle estimate.
    ///
    /// ```
    /// use footfall_controller::{Controller, ControllerConfig};
    /// use footfall_model::camera::mount_pose;
    /// use footfall_model::gait::starting_gait;
    /// use footfall_model::models::Walker;
    /// use footfall_model::poincare::{step, Settings, StepData};
    ///
    /// let s = Settings::default();
    /// let (w, gait) = starting_gait(footfall_model::ModelKind::Cgw, 0.0524, &s).unwrap();
    /// let mut d = StepData::new(&w);
    /// step(&w, &mut d, &gait.x, &gait.u, None, &s).unwrap();
    /// let c = Controller::new(w.clone(), ControllerConfig::default(), &d.q_plus, gait.u.clone());
    /// // before any touchdown the estimate is the start state
    /// assert_eq!(c.sensor_pose_estimate(), mount_pose(&w, &d.q_plus));
    /// assert_eq!(c.odometry_foot(), d.q_plus.base);
    /// ```
    pub fn sensor_pose_estimate(&self) -> SensorPose {
        mount_pose(&self.walker, &self.est.odometry_state())
    }

    /// The odometry's stance foot (x, z), m ([`Estimator::odometry_foot`]).
    pub fn odometry_foot(&self) -> [f64; 2] {
        self.est.odometry_foot()
    }

    /// Covariance of the estimate of [φ, φ̇] (row-major 2k × 2k).
    pub fn covariance(&self) -> &[f64] {
        self.est.covariance()
    }

    /// The estimate of the gyro's rate bias, rad/s, and its variance
    /// ([`ControllerConfig::gyro_bias_std`]; 0 and 0 without the bias state).
    pub fn gyro_bias(&self) -> (f64, f64) {
        (self.est.gyro_bias(), self.est.gyro_bias_variance())
    }

    /// Total mechanical energy of the estimate, J.
    pub fn energy(&self) -> f64 {
        self.walker.energy(self.est.state())
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Index of the last touchdown (0 until the first one).
    pub fn step_index(&self) -> u64 {
        self.step
    }

    /// Time since the last impact, s.
    pub fn time_in_step(&self) -> f64 {
        self.t - self.t_step_start
    }

    /// The controls of the current step.
    pub fn controls(&self) -> &[f64] {
        &self.u
    }

    /// The plan held, if any.
    pub fn plan(&self) -> Option<&ExecutablePlan> {
        self.plan.as_ref()
    }

    pub fn planner_alive(&self) -> bool {
        self.planner_alive
    }

    /// Measurements not used for the update (wrong size, non-finite entries).
    pub fn rejected_measurements(&self) -> u64 {
        self.rejected
    }

    pub fn walker(&self) -> &AnyWalker {
        &self.walker
    }

    pub fn config(&self) -> &ControllerConfig {
        &self.cfg
    }
}
