//! The simulated robot as a zenoh node: the robot's own control loop
//! ([`control_loop`](crate::control_loop), the one `footfall-bridge` runs on the robot) over
//! [`SimHardware`], with the robot's topics ([`RobotTopics`]) and what only a simulation has,
//! added as [`Hooks`]: the range camera's `sensor/scan`, the ground truth `sim/truth`, the
//! lockstep wait for a plan at a touchdown, the sim's real-time pacing, and the end of the
//! terrain or of the steps asked for.
//!
//! One tick at the control rate: sensors → controller → physics, with the touchdown handled at
//! its exact instant. Two clocks:
//! - **real time**: after the first plan (made from the start state, touchdown 0, while the
//!   robot waits as a standing robot would), the loop sleeps to keep sim time on the wall clock
//!   and takes whatever plan has arrived by each touchdown;
//! - **lockstep**: as fast as possible, but at touchdown n+1 it waits for the plan made from
//!   touchdown n (while the planner is alive), so a run does not depend on the machine's speed.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use footfall_controller::{Controller, ControllerConfig, Measurement, Mode, StepSource, Touchdown};
use footfall_model::actuator::{ActuatorUse, FiveLinkActuators, FiveLinkSpec};
use footfall_model::camera::{cast, Camera};
use footfall_model::gait::starting_gait_of;
use footfall_model::poincare::Settings;
use footfall_model::terrain::Terrain;
use footfall_model::{ModelKind, Walker};
use footfall_msgs::config::NetConfig;
use footfall_msgs::net::{NetError, Node, Publisher, Subscriber};
use footfall_msgs::{Scan, SimTruth, TerrainMap, Topic};
pub use footfall_sim::OdometryErrorConfig;
use footfall_sim::{camera_pose, Advance, SensorNoise, World};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::control_loop::{self, Ending as LoopEnding, Hooks, LoopOptions, Stop};
use crate::sim_hardware::SimHardware;
use crate::topics::{network, ns, RobotTopics};
pub use crate::topics::{plan_from_msg, ContinuedStep};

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
    /// The odometry's errors: foot slip at touchdown, encoder and gyro biases (all zero by
    /// default; `footfall sim --odometry-error` sets [`OdometryErrorConfig::realistic`]).
    pub odometry: OdometryErrorConfig,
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
    /// The 5-link's actuators and inertias (the planner must plan with the same).
    pub five_link: FiveLinkSpec,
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
            odometry: OdometryErrorConfig::default(),
            camera: Camera::default(),
            state_rate_hz: 100.0,
            pushes: Vec::new(),
            plan_timeout_s: 30.0,
            startup_timeout_s: 30.0,
            summary: None,
            five_link: FiveLinkSpec::default(),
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
    /// RMS over the scans of |estimated − true| camera position (2-D), m: how far the pose the
    /// scans carry (the controller's odometry) is from where the camera was.
    pub odometry_error_rms_m: f64,
    /// The largest such error over the scans, m.
    pub odometry_error_max_m: f64,
    /// RMS over perception's maps of |map pose − true| camera position at the map's last scan,
    /// m: the pose the map was built with (EKF SLAM's, or the odometry's without SLAM). 0
    /// without perception.
    pub pose_error_rms_m: f64,
    /// The largest such error, m.
    pub pose_error_max_m: f64,
    /// RMS of the last map's height minus the true terrain over its ground cells between the
    /// start and 0.5 m past the last foothold (the ground the plans stood on), not within 3 cm
    /// of a face, a slope break or a gap's lip, m; 0 without a map.
    pub map_rms_height_error_m: f64,
    /// The 5-link's joints, tick by tick, against the thesis robot's modules (`None` for the
    /// CGW).
    pub actuator: Option<ActuatorUse>,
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
    StartState(#[source] footfall_sim::SimError),
    #[error("{0}")]
    Setup(String),
    /// Publishing failed during the walk.
    #[error("the network during the walk: {0}")]
    Walk(String),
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

/// The sim's additions to the robot's loop.
struct SimHooks<'a> {
    cfg: &'a SimConfig,
    topics: RobotTopics,
    scan: Publisher<Scan>,
    truth: Publisher<SimTruth>,
    camera_rng: ChaCha8Rng,
    last_scan_seq: u64,
    scan_every: u64,
    state_every: u64,
    ticks: u64,
    /// The touchdown the last impact was published for.
    last_impact: u64,
    end_x: f64,
    /// Real time: the wall clock at sim time 0.
    wall: Instant,
    summary: SimSummary,
    /// How the walk ended, when a hook ended it.
    ending: Option<Ending>,
    /// The scans' camera position errors |estimated − true|.
    pose_errors: ErrorStats,
    /// Perception's maps, for the pose they were built with; the true camera pose of the
    /// recent scans by sequence number; the errors of the maps' poses; the newest map.
    maps: Subscriber<TerrainMap>,
    scan_truth: std::collections::VecDeque<(u64, footfall_model::camera::SensorPose)>,
    map_pose_errors: ErrorStats,
    last_map: Option<TerrainMap>,
}

/// True camera poses kept for matching maps to their scans.
const SCAN_TRUTH_KEPT: usize = 512;

/// RMS of `map`'s height minus `truth`'s over its ground cells in `[x0, x1]`, leaving out the
/// cells within 3 cm of a face, a slope break or a gap's lip (one cell straddles two heights
/// there); 0 when no cell counts.
pub fn map_height_error(map: &TerrainMap, truth: &Terrain, x0: f64, x1: f64) -> f64 {
    let mut edges = truth.kinks();
    edges.extend(truth.gaps.iter().flat_map(|g| [g[0], g[1]]));
    let (mut sum, mut n) = (0.0, 0u64);
    for (i, (h, f)) in map.heights.iter().zip(&map.flags).enumerate() {
        let x = map.x0 + i as f64 * map.dx;
        if *f != footfall_controller::ground::GROUND
            || x < x0
            || x > x1
            || edges.iter().any(|e| (x - e).abs() < 0.03)
        {
            continue;
        }
        if let footfall_model::terrain::Ground::Solid { z, .. } = truth.ground(x) {
            sum += (h - z).powi(2);
            n += 1;
        }
    }
    if n == 0 {
        0.0
    } else {
        (sum / n as f64).sqrt()
    }
}

/// RMS and maximum of a stream of errors.
#[derive(Debug, Clone, Copy, Default)]
struct ErrorStats {
    sum_sq: f64,
    max: f64,
    count: u64,
}

impl ErrorStats {
    fn add(&mut self, e: f64) {
        self.sum_sq += e * e;
        self.max = self.max.max(e);
        self.count += 1;
    }

    fn rms(&self) -> f64 {
        if self.count == 0 {
            0.0
        } else {
            (self.sum_sq / self.count as f64).sqrt()
        }
    }
}

impl SimHooks<'_> {
    /// A scan cast from the camera's true pose, carrying the pose the robot believes
    /// ([`Controller::sensor_pose_estimate`]: its odometry), as a robot's scans do.
    fn publish_scan(&mut self, world: &World, ctl: &Controller) -> Result<(), NetError> {
        let cam = &self.cfg.camera;
        let truth = camera_pose(world);
        let s = cast(world.walker().terrain(), &truth, cam, &mut self.camera_rng);
        let pose = ctl.sensor_pose_estimate();
        self.pose_errors
            .add((pose.x - truth.x).hypot(pose.z - truth.z));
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
        self.last_scan_seq = self.scan.next_seq();
        self.scan_truth.push_back((self.last_scan_seq, truth));
        if self.scan_truth.len() > SCAN_TRUTH_KEPT {
            self.scan_truth.pop_front();
        }
        self.take_maps();
        self.scan.publish(&mut msg, ns(world.time()))
    }

    /// The maps that have arrived: each one's pose against the camera's true pose at its scan.
    fn take_maps(&mut self) {
        for m in self.maps.drain() {
            if let Some((_, t)) = self.scan_truth.iter().find(|(s, _)| *s == m.last_scan_seq) {
                self.map_pose_errors
                    .add((m.pose_x - t.x).hypot(m.pose_z - t.z));
            }
            self.last_map = Some(m);
        }
    }

    fn publish_state(
        &mut self,
        world: &World,
        ctl: &Controller,
        fallen: bool,
    ) -> Result<(), NetError> {
        self.topics.publish_state(ctl, world.time())?;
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
        self.truth.publish(&mut tr, ns(world.time()))
    }

    /// Real time: sleep until the wall clock reaches sim time (an overrun is caught up on, so
    /// sim time stays on the wall clock on average).
    fn pace(&self, world: &World) {
        if self.cfg.clock == Clock::Realtime {
            let due = Duration::from_secs_f64(world.time());
            let el = self.wall.elapsed();
            if due > el {
                std::thread::sleep(due - el);
            }
        }
    }

    fn end(&mut self, ending: Ending, reason: String) -> Stop {
        self.ending = Some(ending);
        Stop {
            ending: LoopEnding::Finished,
            reason,
        }
    }
}

impl Hooks<SimHardware> for SimHooks<'_> {
    fn before_tick(&mut self, _hw: &mut SimHardware, ctl: &mut Controller) -> Result<(), Stop> {
        self.topics.take_plans(ctl);
        Ok(())
    }

    fn after_control(
        &mut self,
        hw: &mut SimHardware,
        ctl: &Controller,
        m: &Measurement,
        force: &[f64],
    ) -> Result<(), Stop> {
        self.topics
            .publish_feedback(ctl, m, force)
            .map_err(network)?;
        if let Some(u) = self.summary.actuator.as_mut() {
            u.observe(force, &hw.world().state().dphi[..force.len()]);
        }
        if self.ticks.is_multiple_of(self.scan_every) {
            self.publish_scan(hw.world(), ctl).map_err(network)?;
        }
        if self.ticks.is_multiple_of(self.state_every) {
            self.publish_state(hw.world(), ctl, false)
                .map_err(network)?;
        }
        self.ticks += 1;
        Ok(())
    }

    fn after_send(&mut self, hw: &mut SimHardware, _ctl: &Controller) -> Result<(), Stop> {
        self.pace(hw.world());
        Ok(())
    }

    /// Lockstep: the plan made from the previous touchdown is needed now.
    fn before_touchdown(
        &mut self,
        _hw: &mut SimHardware,
        ctl: &mut Controller,
        _m: &Measurement,
    ) -> Result<(), Stop> {
        if self.cfg.clock == Clock::Lockstep
            && self.topics.planner_alive()
            && ctl.mode() == Mode::Walking
        {
            let timeout = Duration::from_secs_f64(self.cfg.plan_timeout_s.max(0.0));
            let waited = self
                .topics
                .newest_plan_from()
                .is_some_and(|b| b >= self.last_impact)
                || self.topics.wait_plan(ctl, self.last_impact, timeout);
            if !waited {
                self.summary.plan_waits_timed_out += 1;
            }
        }
        Ok(())
    }

    fn after_touchdown(
        &mut self,
        hw: &mut SimHardware,
        ctl: &Controller,
        m: &Measurement,
        td: &Touchdown,
    ) -> Result<(), Stop> {
        let world = hw.world();
        self.summary.steps = td.step;
        self.summary.footholds.push(world.stance_foot()[0]);
        self.last_impact = td.step;
        self.topics
            .touchdown(td, ctl.ground_stop(), self.last_scan_seq, m.t)
            .map_err(network)?;
        let world = hw.world();
        tracing::info!(
            step = td.step,
            x = world.stance_foot()[0],
            energy = world.energy(),
            source = crate::topics::source_name(td.source),
            "touchdown"
        );
        let x = world.stance_foot()[0];
        if x >= self.end_x {
            return Err(self.end(Ending::ReachedEnd, format!("reached the end at {x:.2} m")));
        }
        if td.step >= self.cfg.steps {
            return Err(self.end(Ending::StepsDone, format!("walked {} steps", td.step)));
        }
        self.pace(world);
        Ok(())
    }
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
        starting_gait_of(kind, terrain.slope, &Settings::default(), &cfg.five_link)
            .map_err(NodeError::Gait)?;
    let walker = walker.on(terrain.clone());
    let mut x0 = gait.x.clone();
    x0[0] = cfg.start_x;
    let world = World::new(walker.clone(), &x0, &gait.u).map_err(NodeError::StartState)?;
    let noise = SensorNoise {
        encoder_std_rad: cfg.noise.encoder_rad,
        imu_angle_std_rad: cfg.noise.imu_angle_rad,
        imu_rate_std_rad_s: cfg.noise.imu_rate_rad_s,
    };
    let dt = 1.0 / cfg.rate_hz;
    let mut ctl = Controller::new(
        walker.clone(),
        ControllerConfig::default(),
        world.state(),
        gait.u.clone(),
    );
    let mut hw = SimHardware::new(world, noise, cfg.seed, dt)
        .with_pushes(&cfg.pushes)
        .with_odometry_error(cfg.odometry);

    let mut node = Node::open("sim", &cfg.net)?;
    node.announce_config(cfg)?;
    let topics = RobotTopics::declare(&node, kind.name())?;
    let scan = node.publisher::<Scan>(Topic::Scan)?;
    let truth = node.publisher::<SimTruth>(Topic::Truth)?;
    let startup = Duration::from_secs_f64(cfg.startup_timeout_s.max(0.0));
    // ready: their subscribers are declared
    let planner_up = node.watch("planner/ready")?.wait_alive(startup);
    let perception_up = node.watch("perception/ready")?.wait_alive(startup);
    tracing::info!(planner_up, perception_up, "starting the walk");
    // and their subscriptions have reached this session
    if planner_up && !topics.wait_for_planner_subscription(startup) {
        tracing::warn!("no subscriber of robot/impact yet");
    }
    if perception_up && !scan.wait_for_subscribers(startup) {
        tracing::warn!("no subscriber of sensor/scan yet");
    }
    std::thread::sleep(Duration::from_millis(200));

    let mut hooks = SimHooks {
        cfg,
        topics,
        scan,
        truth,
        camera_rng: ChaCha8Rng::seed_from_u64(cfg.seed.wrapping_add(0x5eed)),
        last_scan_seq: 0,
        scan_every: (cfg.rate_hz / cfg.camera.rate_hz.max(1e-3))
            .round()
            .max(1.0) as u64,
        state_every: (cfg.rate_hz / cfg.state_rate_hz.max(1e-3)).round().max(1.0) as u64,
        ticks: 0,
        last_impact: 0,
        end_x,
        wall: Instant::now(),
        summary: SimSummary {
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
            odometry_error_rms_m: 0.0,
            odometry_error_max_m: 0.0,
            pose_error_rms_m: 0.0,
            pose_error_max_m: 0.0,
            map_rms_height_error_m: 0.0,
            actuator: (kind == ModelKind::FiveLink)
                .then(|| ActuatorUse::new(cfg.five_link.actuators, FiveLinkActuators::THESIS)),
        },
        ending: None,
        pose_errors: ErrorStats::default(),
        maps: node.subscriber::<TerrainMap>(Topic::Map)?,
        scan_truth: Default::default(),
        map_pose_errors: ErrorStats::default(),
        last_map: None,
    };
    let start_x = hw.world().stance_foot()[0];
    // a first scan before the first plan, then touchdown 0: the start state, so the planner
    // can plan the first steps
    hooks.publish_scan(hw.world(), &ctl)?;
    let seq = hooks.last_scan_seq;
    hooks
        .topics
        .publish_impact(0, &x0, &gait.u, StepSource::Nominal, seq, 0.0)?;
    // real time too waits at the start state for the first plan, as a robot standing still
    // waits for its planner before it walks: the planner makes it without a deadline (the cold
    // solve of the whole horizon), and the walk's clock starts when it has arrived
    if cfg.clock == Clock::Realtime && hooks.topics.planner_alive() {
        let timeout = Duration::from_secs_f64(cfg.plan_timeout_s.clamp(0.0, 30.0));
        if !hooks.topics.wait_plan(&mut ctl, 0, timeout) {
            hooks.summary.plan_waits_timed_out += 1;
        }
        hooks.wall = Instant::now();
    }
    let options = LoopOptions {
        period: Duration::from_secs_f64(dt),
        paced: false,
        ..LoopOptions::default()
    };
    let run = control_loop::run_with(&mut hw, &mut ctl, &options, stop, &mut hooks);
    let ending = match (hooks.ending, run.ending) {
        (Some(e), _) => e,
        (None, LoopEnding::Interrupted) => Ending::Interrupted,
        (None, LoopEnding::Network) => return Err(NodeError::Walk(run.reason)),
        // the walker stood or fell; a non-finite reading or estimate counts as a fall
        (None, _) => match hw.last_advance() {
            Advance::Stood { .. } => Ending::Stood,
            Advance::Fell(f) => {
                hooks.summary.falls += 1;
                hooks.summary.fall_reason = Some(f.to_string());
                Ending::Fell
            }
            _ => {
                hooks.summary.falls += 1;
                hooks.summary.fall_reason = Some(match hw.impact_error() {
                    Some(e) => format!("impact: {e}"),
                    None => run.reason.clone(),
                });
                Ending::Fell
            }
        },
    };
    // a stand of the physics on a plan's controls has no capture step, so no stop reason yet:
    // give it one, with the planner's word on the step under way (lockstep: wait for it)
    if ending == Ending::Stood && hooks.topics.record.stop_reason.is_none() {
        let n = hooks.last_impact;
        if cfg.clock == Clock::Lockstep && hooks.topics.planner_alive() {
            let timeout = Duration::from_secs_f64(cfg.plan_timeout_s.clamp(0.0, 30.0));
            if hooks.topics.newest_plan_from().is_none_or(|b| b < n) {
                hooks.topics.wait_plan(&mut ctl, n, timeout);
            }
        } else {
            hooks.topics.take_plans(&mut ctl);
        }
        hooks.topics.record.stop_reason = Some(hooks.topics.stood_reason(n));
    }
    hooks.publish_state(hw.world(), &ctl, ending == Ending::Fell)?;
    hooks.take_maps();
    let SimHooks {
        mut summary,
        topics,
        wall,
        pose_errors,
        map_pose_errors,
        last_map,
        ..
    } = hooks;
    summary.odometry_error_rms_m = pose_errors.rms();
    summary.odometry_error_max_m = pose_errors.max;
    summary.pose_error_rms_m = map_pose_errors.rms();
    summary.pose_error_max_m = map_pose_errors.max;
    if let Some(m) = &last_map {
        let last = summary.footholds.last().copied().unwrap_or(start_x);
        summary.map_rms_height_error_m =
            map_height_error(m, hw.world().walker().terrain(), start_x, last + 0.5);
    }
    let world = hw.world();
    let record = topics.record.clone();
    summary.step_sources = record.step_sources;
    summary.continued_plan_reasons = record.continued_plan_reasons;
    summary.stop_reason = record.stop_reason;
    summary.plans_received = record.plans_received;
    summary.plans_rejected = record.plans_rejected;
    summary.plans_invalid = topics.plans_invalid();
    summary.ending = ending;
    summary.reached_end = ending == Ending::ReachedEnd;
    summary.distance_m = world.stance_foot()[0] - start_x;
    summary.sim_time_s = world.time();
    summary.wall_time_s = wall.elapsed().as_secs_f64();
    summary.real_time_factor = summary.sim_time_s / summary.wall_time_s.max(1e-9);
    // let the last messages leave before the session closes
    std::thread::sleep(Duration::from_millis(200));
    Ok(summary)
}
