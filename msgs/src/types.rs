//! The message types, one per topic of DESIGN.md, with their `ros2msg` schemas.
//!
//! Field order in each struct is the wire order; the schema text lists the same fields in the
//! same order with the CDR type that serde's encoding of the Rust type produces (`Vec<f64>` is
//! `float64[]`, `[bool; 2]` is `bool[2]`, `String` is `string`).

use serde::{Deserialize, Serialize};

use crate::check::{all_finite, finite, len, same_len};
use crate::{Invalid, Message};

/// Time of validity, sequence number, source: on every message.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// When the content was true, ns (sim time in the simulator, the robot's clock on hardware).
    pub stamp_ns: u64,
    /// Per-publisher sequence number, from 0.
    pub seq: u64,
    /// The publishing node.
    pub source: String,
}

const HEADER_DEF: &str = "uint64 stamp_ns\nuint64 seq\nstring source\n";

macro_rules! schema {
    ($body:expr) => {
        concat!(
            $body,
            "\n================================================================================\nMSG: footfall_msgs/Header\n",
            "uint64 stamp_ns\nuint64 seq\nstring source\n"
        )
    };
}

macro_rules! header_access {
    () => {
        fn header(&self) -> &Header {
            &self.header
        }
        fn header_mut(&mut self) -> &mut Header {
            &mut self.header
        }
    };
}

fn source_ok(h: &Header) -> Result<(), Invalid> {
    len("header.source", h.source.len())
}

/// `robot/feedback`: the raw sensor readings of one control tick.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Feedback {
    pub header: Header,
    /// Encoders: θ_0 absolute angle of link 0, θ_i relative joint angles, rad.
    pub position: Vec<f64>,
    /// Joint rates (filtered), rad/s.
    pub velocity: Vec<f64>,
    /// Commanded generalized forces of the dynamic links.
    pub effort: Vec<f64>,
    pub imu_angle: f64,
    pub imu_rate: f64,
    /// [stance foot, swing foot].
    pub contact: [bool; 2],
}

impl Message for Feedback {
    const TYPE_NAME: &'static str = "footfall_msgs/msg/Feedback";
    const SCHEMA: &'static str = schema!("footfall_msgs/Header header\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\nfloat64 imu_angle\nfloat64 imu_rate\nbool[2] contact\n");
    header_access!();
    fn validate(&self) -> Result<(), Invalid> {
        source_ok(&self.header)?;
        all_finite("position", &self.position)?;
        all_finite("velocity", &self.velocity)?;
        all_finite("effort", &self.effort)?;
        finite("imu_angle", self.imu_angle)?;
        finite("imu_rate", self.imu_rate)
    }
}

/// `robot/state`: the controller's state estimate.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RobotState {
    pub header: Header,
    /// Steps taken (touchdowns since the start).
    pub step: u64,
    pub time_in_step_s: f64,
    /// 0 walking, 1 safe stop, 2 stopped.
    pub mode: u8,
    /// Stance foot position (the chain's base), m.
    pub stance_x: f64,
    pub stance_z: f64,
    pub hip_x: f64,
    pub hip_z: f64,
    /// Absolute link angles from the vertical, rad, and their rates.
    pub phi: Vec<f64>,
    pub dphi: Vec<f64>,
    pub energy_j: f64,
}

impl Message for RobotState {
    const TYPE_NAME: &'static str = "footfall_msgs/msg/RobotState";
    const SCHEMA: &'static str = schema!("footfall_msgs/Header header\nuint64 step\nfloat64 time_in_step_s\nuint8 mode\nfloat64 stance_x\nfloat64 stance_z\nfloat64 hip_x\nfloat64 hip_z\nfloat64[] phi\nfloat64[] dphi\nfloat64 energy_j\n");
    header_access!();
    fn validate(&self) -> Result<(), Invalid> {
        source_ok(&self.header)?;
        for (f, v) in [
            ("time_in_step_s", self.time_in_step_s),
            ("stance_x", self.stance_x),
            ("stance_z", self.stance_z),
            ("hip_x", self.hip_x),
            ("hip_z", self.hip_z),
            ("energy_j", self.energy_j),
        ] {
            finite(f, v)?;
        }
        all_finite("phi", &self.phi)?;
        all_finite("dphi", &self.dphi)?;
        same_len("dphi", self.dphi.len(), self.phi.len())
    }
}

/// `robot/impact`: the section state measured at touchdown `step`, and the controls executed
/// for the step that starts there.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Impact {
    pub header: Header,
    pub step: u64,
    /// Model name (`cgw`, `five-link`).
    pub model: String,
    /// Measured pre-impact section state x_n.
    pub x: Vec<f64>,
    /// Executed u_n.
    pub u: Vec<f64>,
    /// 0 plan, 1 continued plan, 2 nominal, 3 capture step.
    pub source: u8,
    /// Sequence number of the last range scan published before this touchdown (lockstep
    /// planners wait for a map that includes it).
    pub last_scan_seq: u64,
}

impl Message for Impact {
    const TYPE_NAME: &'static str = "footfall_msgs/msg/Impact";
    const SCHEMA: &'static str = schema!("footfall_msgs/Header header\nuint64 step\nstring model\nfloat64[] x\nfloat64[] u\nuint8 source\nuint64 last_scan_seq\n");
    header_access!();
    fn validate(&self) -> Result<(), Invalid> {
        source_ok(&self.header)?;
        len("model", self.model.len())?;
        all_finite("x", &self.x)?;
        all_finite("u", &self.u)
    }
}

/// `sensor/scan`: one range scan and the pose it was taken from.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Scan {
    pub header: Header,
    pub sensor_x: f64,
    pub sensor_z: f64,
    pub sensor_pitch: f64,
    /// Variance of the pose estimate the scan is placed with, m².
    pub pose_variance: f64,
    pub range_max: f64,
    pub fov: f64,
    /// Camera mount pitch below the horizontal, rad.
    pub mount_pitch: f64,
    pub noise_std: f64,
    /// Ray angles in the sensor frame, rad.
    pub angles: Vec<f64>,
    /// Ranges, m; +inf where the ray returned nothing.
    pub ranges: Vec<f64>,
}

impl Message for Scan {
    const TYPE_NAME: &'static str = "footfall_msgs/msg/Scan";
    const SCHEMA: &'static str = schema!("footfall_msgs/Header header\nfloat64 sensor_x\nfloat64 sensor_z\nfloat64 sensor_pitch\nfloat64 pose_variance\nfloat64 range_max\nfloat64 fov\nfloat64 mount_pitch\nfloat64 noise_std\nfloat64[] angles\nfloat64[] ranges\n");
    header_access!();
    fn validate(&self) -> Result<(), Invalid> {
        source_ok(&self.header)?;
        for (f, v) in [
            ("sensor_x", self.sensor_x),
            ("sensor_z", self.sensor_z),
            ("sensor_pitch", self.sensor_pitch),
            ("pose_variance", self.pose_variance),
            ("range_max", self.range_max),
            ("fov", self.fov),
            ("mount_pitch", self.mount_pitch),
            ("noise_std", self.noise_std),
        ] {
            finite(f, v)?;
        }
        all_finite("angles", &self.angles)?;
        len("ranges", self.ranges.len())?;
        same_len("ranges", self.ranges.len(), self.angles.len())?;
        match self.ranges.iter().find(|r| r.is_nan() || **r < 0.0) {
            Some(r) => Err(Invalid::NotFinite {
                field: "ranges",
                value: *r,
            }),
            None => Ok(()),
        }
    }
}

/// `terrain/map`: the elevation profile with its variance.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TerrainMap {
    pub header: Header,
    /// x of cell 0's centre, and the cell size, m.
    pub x0: f64,
    pub dx: f64,
    pub heights: Vec<f64>,
    /// Height variance, m²; negative marks an unknown cell.
    pub variances: Vec<f64>,
    /// 0 unknown, 1 ground, 2 gap.
    pub flags: Vec<u8>,
    pub extent_min: f64,
    pub extent_max: f64,
    /// The last scan integrated.
    pub last_scan_seq: u64,
    /// The walkable profile made from the map (with the prior outside the perceived extent):
    /// polyline points, a repeated x for a vertical face.
    pub profile_x: Vec<f64>,
    pub profile_z: Vec<f64>,
    /// Detected gaps, flattened [x0, x1] pairs.
    pub gaps: Vec<f64>,
}

impl Message for TerrainMap {
    const TYPE_NAME: &'static str = "footfall_msgs/msg/TerrainMap";
    const SCHEMA: &'static str = schema!("footfall_msgs/Header header\nfloat64 x0\nfloat64 dx\nfloat64[] heights\nfloat64[] variances\nuint8[] flags\nfloat64 extent_min\nfloat64 extent_max\nuint64 last_scan_seq\nfloat64[] profile_x\nfloat64[] profile_z\nfloat64[] gaps\n");
    header_access!();
    fn validate(&self) -> Result<(), Invalid> {
        source_ok(&self.header)?;
        for (f, v) in [
            ("x0", self.x0),
            ("dx", self.dx),
            ("extent_min", self.extent_min),
            ("extent_max", self.extent_max),
        ] {
            finite(f, v)?;
        }
        if self.dx <= 0.0 {
            return Err(Invalid::Inconsistent {
                field: "dx",
                reason: format!("{} is not positive", self.dx),
            });
        }
        all_finite("heights", &self.heights)?;
        all_finite("variances", &self.variances)?;
        same_len("variances", self.variances.len(), self.heights.len())?;
        same_len("flags", self.flags.len(), self.heights.len())?;
        all_finite("profile_x", &self.profile_x)?;
        all_finite("profile_z", &self.profile_z)?;
        same_len("profile_z", self.profile_z.len(), self.profile_x.len())?;
        all_finite("gaps", &self.gaps)?;
        if !self.gaps.len().is_multiple_of(2) {
            return Err(Invalid::Inconsistent {
                field: "gaps",
                reason: "an odd number of gap bounds".into(),
            });
        }
        Ok(())
    }
}

/// `terrain/cost`: the terrain-cost point cloud.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TerrainCost {
    pub header: Header,
    pub x: Vec<f64>,
    pub cost: Vec<f64>,
    pub last_scan_seq: u64,
}

impl Message for TerrainCost {
    const TYPE_NAME: &'static str = "footfall_msgs/msg/TerrainCost";
    const SCHEMA: &'static str =
        schema!("footfall_msgs/Header header\nfloat64[] x\nfloat64[] cost\nuint64 last_scan_seq\n");
    header_access!();
    fn validate(&self) -> Result<(), Invalid> {
        source_ok(&self.header)?;
        all_finite("x", &self.x)?;
        all_finite("cost", &self.cost)?;
        same_len("cost", self.cost.len(), self.x.len())
    }
}

/// `plan`: N steps of u*, x*, K, footholds and predicted energy, with solve statistics.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PlanMsg {
    pub header: Header,
    /// Step i of the plan is executed at touchdown `first_step + i`.
    pub first_step: u64,
    /// The impact this plan was computed from.
    pub based_on_impact: u64,
    pub nx: u32,
    pub nu: u32,
    /// x*_n, row by row (N × nx).
    pub x: Vec<f64>,
    /// u*_n (N × nu).
    pub u: Vec<f64>,
    /// K_n, each nu × nx row-major (N × nu × nx).
    pub k: Vec<f64>,
    pub u_min: Vec<f64>,
    pub u_max: Vec<f64>,
    /// Planned foothold x of each step (N).
    pub footholds: Vec<f64>,
    /// Predicted pre-impact energy of each step (N), J.
    pub energy: Vec<f64>,
    pub step_period_s: f64,
    pub iterations: u32,
    pub cost: f64,
    pub solve_time_s: f64,
    /// The solver's status (`converged`, `deadline`, `seed`, ...).
    pub status: String,
}

impl PlanMsg {
    pub fn steps(&self) -> usize {
        self.footholds.len()
    }
}

impl Message for PlanMsg {
    const TYPE_NAME: &'static str = "footfall_msgs/msg/PlanMsg";
    const SCHEMA: &'static str = schema!("footfall_msgs/Header header\nuint64 first_step\nuint64 based_on_impact\nuint32 nx\nuint32 nu\nfloat64[] x\nfloat64[] u\nfloat64[] k\nfloat64[] u_min\nfloat64[] u_max\nfloat64[] footholds\nfloat64[] energy\nfloat64 step_period_s\nuint32 iterations\nfloat64 cost\nfloat64 solve_time_s\nstring status\n");
    header_access!();
    fn validate(&self) -> Result<(), Invalid> {
        source_ok(&self.header)?;
        len("status", self.status.len())?;
        let (nx, nu) = (self.nx as usize, self.nu as usize);
        if nx == 0 || nu == 0 || nx > 64 || nu > 64 {
            return Err(Invalid::Inconsistent {
                field: "nx",
                reason: format!("nx = {nx}, nu = {nu}: each must be in 1..=64"),
            });
        }
        for (f, v) in [
            ("x", &self.x),
            ("u", &self.u),
            ("k", &self.k),
            ("u_min", &self.u_min),
            ("u_max", &self.u_max),
            ("footholds", &self.footholds),
            ("energy", &self.energy),
        ] {
            all_finite(f, v)?;
        }
        let n = self.footholds.len();
        same_len("x", self.x.len(), n * nx)?;
        same_len("u", self.u.len(), n * nu)?;
        same_len("k", self.k.len(), n * nu * nx)?;
        same_len("u_min", self.u_min.len(), nu)?;
        same_len("u_max", self.u_max.len(), nu)?;
        same_len("energy", self.energy.len(), n)?;
        finite("step_period_s", self.step_period_s)?;
        finite("cost", self.cost)?;
        finite("solve_time_s", self.solve_time_s)
    }
}

/// `planner/status`: one line per planning cycle.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PlannerStatus {
    pub header: Header,
    pub step: u64,
    pub iterations: u32,
    pub cost: f64,
    pub solve_time_s: f64,
    pub deadline_s: f64,
    pub deadline_missed: bool,
    pub status: String,
    pub warnings: Vec<String>,
}

impl Message for PlannerStatus {
    const TYPE_NAME: &'static str = "footfall_msgs/msg/PlannerStatus";
    const SCHEMA: &'static str = schema!("footfall_msgs/Header header\nuint64 step\nuint32 iterations\nfloat64 cost\nfloat64 solve_time_s\nfloat64 deadline_s\nbool deadline_missed\nstring status\nstring[] warnings\n");
    header_access!();
    fn validate(&self) -> Result<(), Invalid> {
        source_ok(&self.header)?;
        len("warnings", self.warnings.len())?;
        finite("cost", self.cost)?;
        finite("solve_time_s", self.solve_time_s)?;
        finite("deadline_s", self.deadline_s)
    }
}

/// `sim/truth`: the simulator's true pose, for evaluation only.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SimTruth {
    pub header: Header,
    pub step: u64,
    pub stance_x: f64,
    pub stance_z: f64,
    pub hip_x: f64,
    pub hip_z: f64,
    pub phi: Vec<f64>,
    pub dphi: Vec<f64>,
    pub energy_j: f64,
    pub fallen: bool,
    pub stood: bool,
}

impl Message for SimTruth {
    const TYPE_NAME: &'static str = "footfall_msgs/msg/SimTruth";
    const SCHEMA: &'static str = schema!("footfall_msgs/Header header\nuint64 step\nfloat64 stance_x\nfloat64 stance_z\nfloat64 hip_x\nfloat64 hip_z\nfloat64[] phi\nfloat64[] dphi\nfloat64 energy_j\nbool fallen\nbool stood\n");
    header_access!();
    fn validate(&self) -> Result<(), Invalid> {
        source_ok(&self.header)?;
        for (f, v) in [
            ("stance_x", self.stance_x),
            ("stance_z", self.stance_z),
            ("hip_x", self.hip_x),
            ("hip_z", self.hip_z),
            ("energy_j", self.energy_j),
        ] {
            finite(f, v)?;
        }
        all_finite("phi", &self.phi)?;
        all_finite("dphi", &self.dphi)
    }
}

/// `config`: a node's configuration as it runs, JSON (every default filled in). Each node
/// publishes it when it starts and once a second after, so a recording of a session of more than
/// a second holds the configuration of every node in it.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct NodeConfig {
    pub header: Header,
    /// The node's name (`sim`, `planner`, `perception`, ...).
    pub node: String,
    /// Its configuration as JSON.
    pub json: String,
}

impl Message for NodeConfig {
    const TYPE_NAME: &'static str = "footfall_msgs/msg/NodeConfig";
    const SCHEMA: &'static str = schema!("footfall_msgs/Header header\nstring node\nstring json\n");
    header_access!();
    fn validate(&self) -> Result<(), Invalid> {
        source_ok(&self.header)?;
        len("node", self.node.len())?;
        len("json", self.json.len())
    }
}

/// The Header's own definition (for tools that want it alone).
pub const HEADER_SCHEMA: &str = HEADER_DEF;

/// Every topic: its key suffix under `footfall/<robot>/`, message type name and schema.
pub const TOPICS: &[(Topic, &str, &str)] = &[
    (Topic::Feedback, Feedback::TYPE_NAME, Feedback::SCHEMA),
    (Topic::State, RobotState::TYPE_NAME, RobotState::SCHEMA),
    (Topic::Impact, Impact::TYPE_NAME, Impact::SCHEMA),
    (Topic::Scan, Scan::TYPE_NAME, Scan::SCHEMA),
    (Topic::Map, TerrainMap::TYPE_NAME, TerrainMap::SCHEMA),
    (Topic::Cost, TerrainCost::TYPE_NAME, TerrainCost::SCHEMA),
    (Topic::Plan, PlanMsg::TYPE_NAME, PlanMsg::SCHEMA),
    (
        Topic::PlannerStatus,
        PlannerStatus::TYPE_NAME,
        PlannerStatus::SCHEMA,
    ),
    (Topic::Truth, SimTruth::TYPE_NAME, SimTruth::SCHEMA),
    (Topic::Config, NodeConfig::TYPE_NAME, NodeConfig::SCHEMA),
];

/// The topics of DESIGN.md.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Topic {
    Feedback,
    State,
    Impact,
    Scan,
    Map,
    Cost,
    Plan,
    PlannerStatus,
    Truth,
    Config,
}

impl Topic {
    /// The key suffix under `footfall/<robot>/`.
    pub fn suffix(self) -> &'static str {
        match self {
            Topic::Feedback => "robot/feedback",
            Topic::State => "robot/state",
            Topic::Impact => "robot/impact",
            Topic::Scan => "sensor/scan",
            Topic::Map => "terrain/map",
            Topic::Cost => "terrain/cost",
            Topic::Plan => "plan",
            Topic::PlannerStatus => "planner/status",
            Topic::Truth => "sim/truth",
            Topic::Config => "config",
        }
    }

    /// The full key expression for a robot.
    pub fn key(self, robot: &str) -> String {
        format!("footfall/{robot}/{}", self.suffix())
    }

    /// Whether the topic is on the control path (real-time priority, drop-oldest delivery):
    /// the plan and the touchdown it is made from. The 1 kHz feedback is telemetry for the
    /// recorder: it must arrive complete, so it is not dropped under load.
    pub fn is_control_path(self) -> bool {
        matches!(self, Topic::Plan | Topic::Impact)
    }

    /// The topic whose key is `key` (`footfall/<robot>/<suffix>`), if any.
    pub fn from_key(key: &str) -> Option<Topic> {
        let rest = key.strip_prefix("footfall/")?;
        let (_, suffix) = rest.split_once('/')?;
        TOPICS.iter().map(|t| t.0).find(|t| t.suffix() == suffix)
    }
}
