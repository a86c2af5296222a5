//! The simulated robot as a zenoh node: the same topics the hardware bridge publishes.
//!
//! One loop at the control rate: sensors → controller → physics, with the touchdown handled at
//! its exact instant. Two clocks:
//! - **real time**: the loop sleeps to keep sim time on the wall clock and takes whatever plan
//!   has arrived by each touchdown;
//! - **lockstep**: as fast as possible, but at touchdown n+1 it waits for the plan made from
//!   touchdown n (while the planner is alive), so a run does not depend on the machine's speed.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use footfall_controller::{
    Controller, ControllerConfig, ExecutablePlan, Mode, StepPlan, StepSource,
};
use footfall_model::camera::{cast, Camera};
use footfall_model::gait::starting_gait;
use footfall_model::poincare::Settings;
use footfall_model::terrain::Terrain;
use footfall_model::{ModelKind, Walker};
use footfall_msgs::config::NetConfig;
use footfall_msgs::net::{NetError, Node};
use footfall_msgs::{Feedback, Impact, PlanMsg, RobotState, Scan, SimTruth, Topic};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::{camera_pose, Advance, SensorNoise, SimRobot, World};

/// Which clock drives the simulation (one enum for every node).
pub use footfall_msgs::Clock;

/// The sim node's configuration (a JSON5 file; every field has a default).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimConfig {
    /// `cgw` or `five-link`.
    pub model: String,
    /// The true terrain (TOML); `None` is flat ground.
    pub terrain: Option<PathBuf>,
    /// Stop after this many steps.
    pub steps: u64,
    /// Where the stance foot starts, m.
    pub start_x: f64,
    /// Controller rate, Hz.
    pub rate_hz: f64,
    pub clock: Clock,
    /// Seed of the sensor noise.
    pub seed: u64,
    pub noise: NoiseConfig,
    pub camera: Camera,
    /// Rate of `robot/state` and `sim/truth`, Hz.
    pub state_rate_hz: f64,
    /// Pushes: [time s, horizontal impulse at the hip N s].
    pub pushes: Vec<[f64; 2]>,
    /// Lockstep: how long to wait for a plan at a touchdown before going on without it, s.
    pub plan_timeout_s: f64,
    /// How long to wait for the planner and perception to come up before walking, s.
    pub startup_timeout_s: f64,
    /// Write the run's summary here as JSON.
    pub summary: Option<PathBuf>,
    pub net: NetConfig,
}

impl footfall_msgs::node::NodeConfig for SimConfig {
    fn net_mut(&mut self) -> &mut NetConfig {
        &mut self.net
    }
    fn set_clock(&mut self, clock: Clock) {
        self.clock = clock;
    }
}

/// Sensor noise (standard deviations).
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NoiseConfig {
    pub encoder_rad: f64,
    pub imu_angle_rad: f64,
    pub imu_rate_rad_s: f64,
}

impl Default for NoiseConfig {
    fn default() -> Self {
        let d = SensorNoise::default();
        NoiseConfig {
            encoder_rad: d.encoder_std_rad,
            imu_angle_rad: d.imu_angle_std_rad,
            imu_rate_rad_s: d.imu_rate_std_rad_s,
        }
    }
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            model: "cgw".into(),
            terrain: None,
            steps: 30,
            start_x: 0.0,
            rate_hz: 1000.0,
            clock: Clock::Lockstep,
            seed: 1,
            noise: NoiseConfig::default(),
            camera: Camera::default(),
            state_rate_hz: 100.0,
            pushes: Vec::new(),
            plan_timeout_s: 30.0,
            startup_timeout_s: 30.0,
            summary: None,
            net: NetConfig::default(),
        }
    }
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Ending {
    /// The stance foot passed 1 m before the terrain's last point.
    ReachedEnd,
    /// The step budget ran out.
    StepsDone,
    /// The safe stop: the walker stands.
    Stood,
    Fell,
    /// Ctrl-C.
    Interrupted,
}

/// What a run did.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SimSummary {
    pub model: String,
    pub steps: u64,
    pub distance_m: f64,
    pub falls: u64,
    pub fall_reason: Option<String>,
    pub ending: Ending,
    pub reached_end: bool,
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    pub real_time_factor: f64,
    pub footholds: Vec<f64>,
    /// Where each touchdown's controls came from: plan, continued_plan, nominal, capture_step.
    pub step_sources: Vec<String>,
    /// Why each `continued_plan` step ran on an older plan, in step order.
    pub continued_plan_reasons: Vec<ContinuedStep>,
    /// Why the controller took its capture step (the safe stop), if it did.
    pub stop_reason: Option<String>,
    pub plans_received: u64,
    pub plans_invalid: u64,
    pub plans_rejected: u64,
    pub plan_waits_timed_out: u64,
}

/// A touchdown that ran on an older plan, and why no newer plan covered it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContinuedStep {
    pub step: u64,
    pub reason: String,
}

/// What the sim knows of the plans made from each touchdown: the planner's reason when the plan
/// it sent was not a new one (an older plan sent again, or a stop), or why the controller
/// refused it.
#[derive(Debug, Default)]
struct PlanLog {
    /// based_on_impact → (the planner's `continued_reason`, the controller's refusal).
    made_from: std::collections::BTreeMap<u64, (String, Option<String>)>,
    /// The newest impact a received plan was made from.
    newest: Option<u64>,
}

impl PlanLog {
    /// Why touchdown `n`, run on an older plan (`continued_plan`) or on the capture step, had no
    /// new plan: the plan for it is made from touchdown n - 1.
    fn reason(&self, n: u64) -> String {
        let from = n.saturating_sub(1);
        match self.made_from.get(&from) {
            Some((why, _)) if !why.is_empty() => why.clone(),
            Some((_, Some(e))) => format!("the plan made from touchdown {from} was refused: {e}"),
            Some(_) => format!(
                "the plan made from touchdown {from} does not cover touchdown {n} from the \
                 measured state"
            ),
            None => match self.made_from.keys().next_back() {
                Some(k) => format!(
                    "no plan made from touchdown {from} had arrived (the newest was made from \
                     touchdown {k})"
                ),
                None => format!("no plan had arrived by touchdown {n}"),
            },
        }
    }
}

/// Hand a received plan to the controller and note what became of it. A plan without steps is
/// the planner's stop: the controller keeps what it has, which no longer covers the next
/// touchdown, and takes its capture step there.
fn deliver(p: &PlanMsg, ctl: &mut Controller, summary: &mut SimSummary, log: &mut PlanLog) {
    log.newest = log.newest.max(Some(p.based_on_impact));
    let refused = if p.steps() == 0 {
        summary.plans_received += 1;
        None
    } else {
        match ctl.set_plan(plan_from_msg(p)) {
            Ok(()) => {
                summary.plans_received += 1;
                None
            }
            Err(e) => {
                summary.plans_rejected += 1;
                tracing::warn!(reason = %e, "plan rejected by the controller");
                Some(e.to_string())
            }
        }
    };
    log.made_from
        .insert(p.based_on_impact, (p.continued_reason.clone(), refused));
    if log.made_from.len() > 64 {
        log.made_from.pop_first();
    }
}

#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    #[error(transparent)]
    Net(#[from] NetError),
    #[error("terrain {path}: {source}")]
    TerrainRead {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("terrain {path}: {source}")]
    Terrain {
        path: PathBuf,
        source: footfall_model::terrain::TerrainError,
    },
    #[error("no starting gait: {0}")]
    Gait(#[source] footfall_model::ModelError),
    #[error("the start state: {0}")]
    StartState(#[source] crate::SimError),
    #[error("{0}")]
    Setup(String),
}

fn source_code(s: StepSource) -> u8 {
    match s {
        StepSource::Plan => 0,
        StepSource::ContinuedPlan => 1,
        StepSource::Nominal => 2,
        StepSource::CaptureStep => 3,
    }
}

fn source_name(s: StepSource) -> &'static str {
    match s {
        StepSource::Plan => "plan",
        StepSource::ContinuedPlan => "continued_plan",
        StepSource::Nominal => "nominal",
        StepSource::CaptureStep => "capture_step",
    }
}

/// The controller's plan from a message (sizes were validated on receipt).
pub fn plan_from_msg(m: &PlanMsg) -> ExecutablePlan {
    let (nx, nu) = (m.nx as usize, m.nu as usize);
    let steps = (0..m.steps())
        .map(|i| StepPlan {
            x: m.x[i * nx..(i + 1) * nx].to_vec(),
            u: m.u[i * nu..(i + 1) * nu].to_vec(),
            k: m.k[i * nu * nx..(i + 1) * nu * nx].to_vec(),
        })
        .collect();
    ExecutablePlan {
        first_step: m.first_step,
        steps,
        u_min: m.u_min.clone(),
        u_max: m.u_max.clone(),
    }
}

/// Load a terrain file, or flat ground.
pub fn load_terrain(path: Option<&PathBuf>) -> Result<Terrain, NodeError> {
    match path {
        None => Ok(Terrain::flat()),
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|source| NodeError::TerrainRead {
                path: p.clone(),
                source,
            })?;
            Terrain::from_toml_str(&text).map_err(|source| NodeError::Terrain {
                path: p.clone(),
                source,
            })
        }
    }
}

fn ns(t: f64) -> u64 {
    (t.max(0.0) * 1e9).round() as u64
}

/// Run the simulated robot until the walk ends or `stop` is set.
pub fn run(cfg: &SimConfig, stop: &AtomicBool) -> Result<SimSummary, NodeError> {
    let kind: ModelKind = cfg.model.parse().map_err(|e: String| NodeError::Setup(e))?;
    if kind == ModelKind::Nip {
        return Err(NodeError::Setup(
            "the NIP has no controller to simulate; use cgw or five-link".into(),
        ));
    }
    if !(cfg.rate_hz.is_finite() && cfg.rate_hz >= 10.0) {
        return Err(NodeError::Setup(format!(
            "rate_hz = {} (needs at least 10 Hz)",
            cfg.rate_hz
        )));
    }
    let terrain = load_terrain(cfg.terrain.as_ref())?;
    let end_x = terrain.x_range().1 - 1.0;
    let (walker, gait) =
        starting_gait(kind, terrain.slope, &Settings::default()).map_err(NodeError::Gait)?;
    let walker = walker.on(terrain.clone());
    let mut x0 = gait.x.clone();
    x0[0] = cfg.start_x;
    let world = World::new(walker.clone(), &x0, &gait.u).map_err(NodeError::StartState)?;
    let noise = SensorNoise {
        encoder_std_rad: cfg.noise.encoder_rad,
        imu_angle_std_rad: cfg.noise.imu_angle_rad,
        imu_rate_std_rad_s: cfg.noise.imu_rate_rad_s,
    };
    let mut robot = SimRobot::new(world, ControllerConfig::default(), &gait.u, noise, cfg.seed)
        .with_pushes(&cfg.pushes);
    let mut cam_rng = ChaCha8Rng::seed_from_u64(cfg.seed.wrapping_add(0x5eed));

    let mut node = Node::open("sim", &cfg.net)?;
    node.announce_config(cfg)?;
    let mut pub_feedback = node.publisher::<Feedback>(Topic::Feedback)?;
    let mut pub_state = node.publisher::<RobotState>(Topic::State)?;
    let mut pub_impact = node.publisher::<Impact>(Topic::Impact)?;
    let mut pub_scan = node.publisher::<Scan>(Topic::Scan)?;
    let mut pub_truth = node.publisher::<SimTruth>(Topic::Truth)?;
    let sub_plan = node.subscriber::<PlanMsg>(Topic::Plan)?;
    let mut planner = node.watch("planner")?;
    let startup = Duration::from_secs_f64(cfg.startup_timeout_s.max(0.0));
    // ready: their subscribers are declared
    let planner_up = node.watch("planner/ready")?.wait_alive(startup);
    let perception_up = node.watch("perception/ready")?.wait_alive(startup);
    tracing::info!(planner_up, perception_up, "starting the walk");
    // and their subscriptions have reached this session
    if planner_up && !pub_impact.wait_for_subscribers(startup) {
        tracing::warn!("no subscriber of robot/impact yet");
    }
    if perception_up && !pub_scan.wait_for_subscribers(startup) {
        tracing::warn!("no subscriber of sensor/scan yet");
    }
    std::thread::sleep(Duration::from_millis(200));

    let dt = 1.0 / cfg.rate_hz;
    let scan_every = (cfg.rate_hz / cfg.camera.rate_hz.max(1e-3))
        .round()
        .max(1.0) as u64;
    let state_every = (cfg.rate_hz / cfg.state_rate_hz.max(1e-3)).round().max(1.0) as u64;
    let k = walker.chain().dynamic_dof();
    let mut summary = SimSummary {
        model: kind.name().into(),
        steps: 0,
        distance_m: 0.0,
        falls: 0,
        fall_reason: None,
        ending: Ending::Interrupted,
        reached_end: false,
        sim_time_s: 0.0,
        wall_time_s: 0.0,
        real_time_factor: 0.0,
        footholds: Vec::new(),
        step_sources: Vec::new(),
        continued_plan_reasons: Vec::new(),
        stop_reason: None,
        plans_received: 0,
        plans_invalid: 0,
        plans_rejected: 0,
        plan_waits_timed_out: 0,
    };
    let start_x = robot.world().stance_foot()[0];
    let wall = Instant::now();
    let mut last_impact: u64 = 0;
    // touchdown 0: the start state, so the planner can plan the first steps
    let mut impact = Impact {
        step: 0,
        model: kind.name().into(),
        x: x0.clone(),
        u: gait.u.clone(),
        source: source_code(StepSource::Nominal),
        last_scan_seq: 0,
        ..Default::default()
    };
    let mut last_scan_seq = 0u64;
    let mut have_scan = false;
    // a first scan before the first plan
    publish_scan(
        robot.world(),
        &cfg.camera,
        &mut cam_rng,
        &mut pub_scan,
        &mut have_scan,
        &mut last_scan_seq,
    )?;
    impact.last_scan_seq = last_scan_seq;
    pub_impact.publish(&mut impact, 0)?;
    let mut tick: u64 = 0;
    let mut plan_log = PlanLog::default();
    let ending = loop {
        if stop.load(Ordering::Relaxed) {
            break Ending::Interrupted;
        }
        // plans and the planner's liveliness
        while let Some(p) = sub_plan.try_recv() {
            deliver(&p, robot.controller_mut(), &mut summary, &mut plan_log);
        }
        robot.controller_mut().set_planner_alive(planner.alive());
        let advance = robot.tick(dt, |r| {
            let (world, ctl, m) = (r.world(), r.controller(), r.measurement());
            let t = world.time();
            let mut fb = Feedback {
                position: m.encoders.clone(),
                velocity: ctl.estimate().dphi[..k].to_vec(),
                effort: r.force().to_vec(),
                imu_angle: m.imu_angle,
                imu_rate: m.imu_rate,
                contact: m.contact,
                ..Default::default()
            };
            pub_feedback.publish(&mut fb, ns(t))?;
            if tick.is_multiple_of(scan_every) {
                publish_scan(
                    world,
                    &cfg.camera,
                    &mut cam_rng,
                    &mut pub_scan,
                    &mut have_scan,
                    &mut last_scan_seq,
                )?;
            }
            if tick.is_multiple_of(state_every) {
                publish_state(world, ctl, &mut pub_state, &mut pub_truth, false)?;
            }
            Ok::<(), NetError>(())
        })?;
        tick += 1;
        match advance {
            Advance::Ran => {}
            Advance::Touchdown { t } => {
                // lockstep: the plan made from the previous touchdown is needed now
                if cfg.clock == Clock::Lockstep
                    && planner.alive()
                    && robot.controller().mode() == Mode::Walking
                {
                    let waited = plan_log.newest.is_some_and(|b| b >= last_impact)
                        || wait_plan(
                            &sub_plan,
                            robot.controller_mut(),
                            &mut planner,
                            last_impact,
                            cfg,
                            &mut summary,
                            &mut plan_log,
                        );
                    if !waited {
                        summary.plan_waits_timed_out += 1;
                    }
                }
                let td = match robot.touchdown() {
                    Ok(td) => td,
                    Err(e) => {
                        summary.falls += 1;
                        summary.fall_reason = Some(format!("impact: {e}"));
                        break Ending::Fell;
                    }
                };
                let world = robot.world();
                summary.steps = td.step;
                summary.footholds.push(world.stance_foot()[0]);
                summary.step_sources.push(source_name(td.source).into());
                match td.source {
                    StepSource::ContinuedPlan => {
                        let reason = plan_log.reason(td.step);
                        tracing::info!(step = td.step, %reason, "continued plan");
                        summary.continued_plan_reasons.push(ContinuedStep {
                            step: td.step,
                            reason,
                        });
                    }
                    StepSource::CaptureStep if summary.stop_reason.is_none() => {
                        summary.stop_reason = Some(if planner.alive() {
                            plan_log.reason(td.step)
                        } else {
                            "the planner is gone".into()
                        });
                    }
                    _ => {}
                }
                last_impact = td.step;
                let mut imp = Impact {
                    step: td.step,
                    model: kind.name().into(),
                    x: td.x.clone(),
                    u: td.u.clone(),
                    source: source_code(td.source),
                    last_scan_seq,
                    ..Default::default()
                };
                pub_impact.publish(&mut imp, ns(t))?;
                tracing::info!(
                    step = td.step,
                    x = world.stance_foot()[0],
                    energy = world.energy(),
                    source = source_name(td.source),
                    "touchdown"
                );
                if world.stance_foot()[0] >= end_x {
                    break Ending::ReachedEnd;
                }
                if td.step >= cfg.steps {
                    break Ending::StepsDone;
                }
            }
            Advance::Stood { .. } => break Ending::Stood,
            Advance::Fell(f) => {
                summary.falls += 1;
                summary.fall_reason = Some(f.to_string());
                break Ending::Fell;
            }
        }
        if cfg.clock == Clock::Realtime {
            let due = Duration::from_secs_f64(robot.world().time());
            let el = wall.elapsed();
            if due > el {
                std::thread::sleep(due - el);
            }
        }
    };
    let world = robot.world();
    publish_state(
        world,
        robot.controller(),
        &mut pub_state,
        &mut pub_truth,
        ending == Ending::Fell,
    )?;
    summary.ending = ending;
    summary.reached_end = ending == Ending::ReachedEnd;
    summary.distance_m = world.stance_foot()[0] - start_x;
    summary.sim_time_s = world.time();
    summary.wall_time_s = wall.elapsed().as_secs_f64();
    summary.real_time_factor = summary.sim_time_s / summary.wall_time_s.max(1e-9);
    summary.plans_invalid = sub_plan.invalid();
    // let the last messages leave before the session closes
    std::thread::sleep(Duration::from_millis(200));
    Ok(summary)
}

fn wait_plan(
    sub: &footfall_msgs::net::Subscriber<PlanMsg>,
    ctl: &mut Controller,
    planner: &mut footfall_msgs::net::Liveliness,
    based_on: u64,
    cfg: &SimConfig,
    summary: &mut SimSummary,
    log: &mut PlanLog,
) -> bool {
    let end = Instant::now() + Duration::from_secs_f64(cfg.plan_timeout_s.max(0.0));
    while Instant::now() < end {
        if let Some(p) = sub.recv_timeout(Duration::from_millis(50)) {
            let fresh = p.based_on_impact >= based_on;
            deliver(&p, ctl, summary, log);
            if fresh {
                return true;
            }
        }
        if !planner.alive() {
            ctl.set_planner_alive(false);
            return false;
        }
    }
    false
}

fn publish_scan(
    world: &World,
    cam: &Camera,
    rng: &mut ChaCha8Rng,
    publ: &mut footfall_msgs::net::Publisher<Scan>,
    have: &mut bool,
    last_seq: &mut u64,
) -> Result<(), NetError> {
    let pose = camera_pose(world);
    let s = cast(world.walker().terrain(), &pose, cam, rng);
    let mut msg = Scan {
        sensor_x: pose.x,
        sensor_z: pose.z,
        sensor_pitch: pose.pitch_rad,
        pose_variance: 0.0,
        range_max: cam.range_max_m,
        fov: cam.fov_rad,
        mount_pitch: cam.pitch_rad,
        noise_std: cam.noise_std_m,
        angles: s.angles,
        ranges: s.ranges,
        ..Default::default()
    };
    *last_seq = publ.next_seq();
    *have = true;
    publ.publish(&mut msg, ns(world.time()))
}

fn publish_state(
    world: &World,
    ctl: &Controller,
    pub_state: &mut footfall_msgs::net::Publisher<RobotState>,
    pub_truth: &mut footfall_msgs::net::Publisher<SimTruth>,
    fallen: bool,
) -> Result<(), NetError> {
    let est = ctl.estimate();
    let walker = world.walker();
    let n = est.n;
    let hip = walker
        .chain()
        .joint(est.base, &est.phi[..n], walker.hip_joint());
    let mut st = RobotState {
        step: ctl.step_index(),
        time_in_step_s: ctl.time_in_step(),
        mode: match ctl.mode() {
            Mode::Walking => 0,
            Mode::SafeStop => 1,
            Mode::Stopped => 2,
        },
        stance_x: est.base[0],
        stance_z: est.base[1],
        hip_x: hip[0],
        hip_z: hip[1],
        phi: est.phi[..n].to_vec(),
        dphi: est.dphi[..n].to_vec(),
        energy_j: ctl.energy(),
        ..Default::default()
    };
    let t = ns(world.time());
    pub_state.publish(&mut st, t)?;
    let q = world.state();
    let h = world.hip();
    let f = world.stance_foot();
    let mut tr = SimTruth {
        step: world.step_index(),
        stance_x: f[0],
        stance_z: f[1],
        hip_x: h[0],
        hip_z: h[1],
        phi: q.phi[..q.n].to_vec(),
        dphi: q.dphi[..q.n].to_vec(),
        energy_j: world.energy(),
        fallen,
        stood: world.is_standing(),
        ..Default::default()
    };
    pub_truth.publish(&mut tr, t)
}
