//! The 3D scene of a walk, as Foxglove draws it: a pure function of the latest messages.
//!
//! footfall's world is the walking plane (x forward, z up); Foxglove's is 3D with z up, so a
//! planar point (x, z) is drawn at (x, 0, z) and the walk is seen from the side.
//!
//! Entities (each replaces the one of the same id on every update, so a client that connects
//! late sees the whole scene at the next update):
//! - `walker`: the controller's estimate (`robot/state`): the links from the stance foot through
//!   the chain's joints ([`Chain::joint`] on the absolute angles φ), the stance leg blue, the
//!   swing leg orange, the 5-link's torso up to its camera ([`mount_pose`]), a sphere at the hip,
//!   one at the camera, and a label with the step and the energy;
//! - `walker/truth`: the simulator's true pose (`sim/truth`), pale, behind the estimate;
//! - `terrain/true`: the terrain the simulated robot walks on (a file; gaps left open);
//! - `terrain/map`: perception's walkable profile and gaps (`terrain/map`), in the map's frame;
//! - `plan/footholds`: the current plan's footholds (`plan`) on the mapped ground;
//! - `scan/rays`: the last range scan (`sensor/scan`) from the pose it carries to every return.
//!
//! The model is told by the number of links in the state (2: the compass gait walker, 5: the
//! 5-link); a state of any other size draws no walker.

use footfall_model::camera::{mount_pose, ray_direction, Camera, SensorPose};
use footfall_model::chain::Chain;
use footfall_model::models::{AnyWalker, FullState, Walker};
use footfall_model::terrain::Terrain;
use footfall_model::{ModelKind, MAX_LINKS};
use footfall_msgs::{
    decode, Feedback, Impact, Invalid, NodeConfig, PlanMsg, PlannerStatus, RobotState, Scan,
    SimTruth, TerrainCost, TerrainMap, Topic,
};
use foxglove::messages::{
    line_primitive, Color, FrameTransform, LinePrimitive, Point3, Pose, Quaternion, SceneEntity,
    SceneUpdate, SpherePrimitive, TextPrimitive, Timestamp, Vector3,
};

/// The frame every entity is drawn in.
pub const WORLD_FRAME: &str = "world";
/// The frame that follows the walker's hip along x (published as a [`FrameTransform`] from
/// [`WORLD_FRAME`]), for a 3D panel that follows the walk.
pub const WALKER_FRAME: &str = "walker";

/// Terrain drawn at most this far from x = 0, m (the flat terrain's profile spans ±1e6 m).
const TERRAIN_EXTENT_M: f64 = 1000.0;

/// A valid message of one of footfall's topics, decoded: what the scene reads, or only checked.
#[derive(Debug, Clone)]
pub enum Input {
    State(RobotState),
    Truth(SimTruth),
    Map(TerrainMap),
    Plan(PlanMsg),
    Scan(Scan),
    Config(NodeConfig),
    /// A valid message the scene does not draw.
    Other,
}

/// Decode and validate a message of `topic` (every topic, so nothing invalid is forwarded).
pub fn decode_input(topic: Topic, bytes: &[u8]) -> Result<Input, Invalid> {
    Ok(match topic {
        Topic::State => Input::State(decode(bytes)?),
        Topic::Truth => Input::Truth(decode(bytes)?),
        Topic::Map => Input::Map(decode(bytes)?),
        Topic::Plan => Input::Plan(decode(bytes)?),
        Topic::Scan => Input::Scan(decode(bytes)?),
        Topic::Config => Input::Config(decode(bytes)?),
        Topic::Feedback => decode::<Feedback>(bytes).map(|_| Input::Other)?,
        Topic::Impact => decode::<Impact>(bytes).map(|_| Input::Other)?,
        Topic::Cost => decode::<TerrainCost>(bytes).map(|_| Input::Other)?,
        Topic::PlannerStatus => decode::<PlannerStatus>(bytes).map(|_| Input::Other)?,
    })
}

/// A planar pose of the walker's links.
#[derive(Debug, Clone, PartialEq)]
struct Pose2 {
    stance: [f64; 2],
    phi: Vec<f64>,
}

/// The latest of everything the scene draws.
#[derive(Debug)]
pub struct Scene {
    walkers: Vec<AnyWalker>,
    estimate: Option<(Pose2, u64, f64)>,
    truth: Option<Pose2>,
    true_terrain: Option<Terrain>,
    /// Whether the true terrain was given (a file named in the view's configuration): the sim's
    /// announced terrain does not replace it.
    terrain_fixed: bool,
    /// The terrain file the sim announced, once read (it is announced every second).
    announced: Option<String>,
    map: Option<Terrain>,
    footholds: Vec<f64>,
    scan: Option<Scan>,
}

impl Scene {
    /// An empty scene; `true_terrain` is drawn from the start (otherwise the terrain file the
    /// simulated robot announces in its configuration is, once it is seen and readable).
    pub fn new(true_terrain: Option<Terrain>) -> Scene {
        let walkers = [ModelKind::Cgw, ModelKind::FiveLink]
            .into_iter()
            .filter_map(|k| AnyWalker::new(k, Terrain::flat()).ok())
            .collect();
        Scene {
            walkers,
            estimate: None,
            truth: None,
            terrain_fixed: true_terrain.is_some(),
            true_terrain,
            announced: None,
            map: None,
            footholds: Vec::new(),
            scan: None,
        }
    }

    /// Take in a message. Returns true when the walker moved (time for an update).
    pub fn on_input(&mut self, input: &Input) -> bool {
        match input {
            Input::State(s) => {
                let pose = Pose2 {
                    stance: [s.stance_x, s.stance_z],
                    phi: s.phi.clone(),
                };
                self.estimate = Some((pose, s.step, s.energy_j));
                return true;
            }
            Input::Truth(t) => {
                self.truth = Some(Pose2 {
                    stance: [t.stance_x, t.stance_z],
                    phi: t.phi.clone(),
                })
            }
            Input::Map(m) => {
                if let Some(t) = mapped_terrain(m) {
                    self.map = Some(t);
                }
            }
            Input::Plan(p) => self.footholds.clone_from(&p.footholds),
            Input::Scan(s) => self.scan = Some(s.clone()),
            Input::Config(c) if c.node == "sim" && !self.terrain_fixed => self.on_sim_config(c),
            Input::Config(_) | Input::Other => {}
        }
        false
    }

    /// The sim announces its configuration every second; its `terrain` is a file on this
    /// machine in an all-in-sim run.
    fn on_sim_config(&mut self, c: &NodeConfig) {
        let Ok(v) = serde_json::from_str::<serde_json::Value>(&c.json) else {
            return;
        };
        let Some(path) = v.get("terrain").and_then(|t| t.as_str()) else {
            return;
        };
        if self.announced.as_deref() == Some(path) {
            return;
        }
        self.announced = Some(path.to_owned());
        match std::fs::read_to_string(path)
            .map_err(|e| e.to_string())
            .and_then(|t| Terrain::from_toml_str(&t).map_err(|e| e.to_string()))
        {
            Ok(t) => {
                tracing::info!(file = path, "drawing the sim's terrain");
                self.true_terrain = Some(t);
            }
            Err(e) => tracing::warn!(file = path, reason = %e, "cannot draw the sim's terrain"),
        }
    }

    /// The walker frame's transform: the estimated hip's x, on the ground line.
    pub fn walker_transform(&self, now: Timestamp) -> Option<FrameTransform> {
        let (pose, _, _) = self.estimate.as_ref()?;
        let (walker, q) = self.posed(pose)?;
        let hip = walker
            .chain()
            .joint(q.base, &q.phi[..q.n], walker.hip_joint());
        Some(FrameTransform {
            timestamp: Some(now),
            parent_frame_id: WORLD_FRAME.into(),
            child_frame_id: WALKER_FRAME.into(),
            translation: Some(Vector3 {
                x: hip[0],
                y: 0.0,
                z: 0.0,
            }),
            rotation: Some(IDENTITY),
        })
    }

    /// Every entity of the scene as it stands.
    pub fn update(&self, now: Timestamp) -> SceneUpdate {
        let entity = |id: &str| SceneEntity {
            timestamp: Some(now),
            frame_id: WORLD_FRAME.into(),
            id: id.into(),
            ..Default::default()
        };
        let mut entities = Vec::new();
        if let Some(t) = &self.true_terrain {
            let mut e = entity("terrain/true");
            e.lines
                .push(line_list(terrain_segments(t, 0.05), 0.02, TRUE_GROUND));
            entities.push(e);
        }
        if let Some(m) = &self.map {
            let mut e = entity("terrain/map");
            e.lines
                .push(line_list(terrain_segments(m, 0.0), 0.01, MAPPED_GROUND));
            entities.push(e);
        }
        let mut e = entity("plan/footholds");
        for &x in &self.footholds {
            let z = self
                .map
                .as_ref()
                .or(self.true_terrain.as_ref())
                .map_or(0.0, |t| t.height(x));
            e.spheres.push(sphere([x, z], -0.02, 0.05, FOOTHOLD));
        }
        entities.push(e);
        let mut e = entity("scan/rays");
        if let Some(s) = &self.scan {
            e.lines.push(line_list(rays(s), 0.002, RAY));
        }
        entities.push(e);
        if let Some(pose) = &self.truth {
            let mut e = entity("walker/truth");
            if self
                .draw_walker(&mut e, pose, 0.03, [TRUTH, TRUTH, TRUTH])
                .is_some()
            {
                entities.push(e);
            }
        }
        if let Some((pose, step, energy)) = &self.estimate {
            let mut e = entity("walker");
            if let Some(hip) = self.draw_walker(&mut e, pose, -0.03, [STANCE, SWING, TORSO]) {
                e.texts.push(TextPrimitive {
                    pose: Some(at([hip[0], hip[1] + 0.35], 0.0)),
                    billboard: true,
                    font_size: 14.0,
                    scale_invariant: true,
                    color: Some(LABEL),
                    text: format!("step {step}  E = {energy:.2} J"),
                });
                entities.push(e);
            }
        }
        SceneUpdate {
            deletions: Vec::new(),
            entities,
        }
    }

    /// The model whose chain has as many links as the pose, and its full state.
    fn posed(&self, pose: &Pose2) -> Option<(&AnyWalker, FullState<f64>)> {
        let n = pose.phi.len();
        let walker = self.walkers.iter().find(|w| w.chain().dof() == n)?;
        if n > MAX_LINKS {
            return None;
        }
        let mut q = FullState::zeros(n);
        q.phi[..n].copy_from_slice(&pose.phi);
        q.base = pose.stance;
        Some((walker, q))
    }

    /// The walker's links into `e` at depth `y`; returns the hip.
    fn draw_walker(
        &self,
        e: &mut SceneEntity,
        pose: &Pose2,
        y: f64,
        [stance, swing, torso]: [Color; 3],
    ) -> Option<[f64; 2]> {
        let (walker, q) = self.posed(pose)?;
        let links = links(walker, &q);
        let strip = |pts: &[[f64; 2]], color| LinePrimitive {
            r#type: line_primitive::Type::LineStrip as i32,
            pose: Some(at([0.0, 0.0], 0.0)),
            thickness: 0.03,
            scale_invariant: false,
            points: pts.iter().map(|p| point(*p, y)).collect(),
            color: Some(color),
            ..Default::default()
        };
        e.lines.push(strip(&links.stance, stance));
        e.lines.push(strip(&links.swing, swing));
        e.lines.push(strip(&[links.hip, links.camera], torso));
        e.spheres.push(sphere(links.hip, y, 0.06, torso));
        e.spheres.push(sphere(links.camera, y, 0.04, RAY));
        Some(links.hip)
    }
}

/// Where the walker's links are: the stance leg from the foot to the hip, the swing leg from
/// the hip to its foot (the chain's joints in order), the camera on the body.
#[derive(Debug, Clone, PartialEq)]
pub struct Links {
    pub stance: Vec<[f64; 2]>,
    pub swing: Vec<[f64; 2]>,
    pub hip: [f64; 2],
    /// The range camera ([`mount_pose`]): the 5-link's torso top, the CGW's hip.
    pub camera: [f64; 2],
}

/// The links of `walker` at the full state `q`.
pub fn links(walker: &AnyWalker, q: &FullState<f64>) -> Links {
    let chain: &Chain = walker.chain();
    let phi = &q.phi[..q.n];
    let joints: Vec<[f64; 2]> = (0..=q.n).map(|k| chain.joint(q.base, phi, k)).collect();
    let h = walker.hip_joint();
    let cam = mount_pose(walker, q);
    Links {
        stance: joints[..=h].to_vec(),
        swing: joints[h..].to_vec(),
        hip: joints[h],
        camera: [cam.x, cam.z],
    }
}

/// Perception's walkable profile as a terrain (validated as a file would be); `None` when it
/// is not one (the last good map stays drawn).
fn mapped_terrain(m: &TerrainMap) -> Option<Terrain> {
    match Terrain::new("map", m.profile_points(), m.gap_intervals(), 0.0) {
        Ok(t) => Some(t),
        Err(e) => {
            tracing::debug!(reason = %e, "the map's profile is not drawable");
            None
        }
    }
}

/// The ground of `t` as line segments (pairs of points), gaps left open, at depth `y`.
pub fn terrain_segments(t: &Terrain, y: f64) -> Vec<Point3> {
    let slope = t.slope.tan();
    let clip = |x: f64| x.clamp(-TERRAIN_EXTENT_M, TERRAIN_EXTENT_M);
    let mut pts: Vec<[f64; 2]> = t
        .profile
        .iter()
        .map(|p| [clip(p[0]), p[1] - clip(p[0]) * slope])
        .collect();
    // the gap lips, where the polyline breaks
    for g in &t.gaps {
        for x in *g {
            let i = pts.partition_point(|p| p[0] < x);
            pts.insert(i, [x, t.height(x)]);
        }
    }
    let in_gap = |x: f64| t.gaps.iter().any(|g| g[0] < x && x < g[1]);
    let mut out = Vec::new();
    for w in pts.windows(2) {
        if w[0] != w[1] && !in_gap(0.5 * (w[0][0] + w[1][0])) {
            out.push(point(w[0], y));
            out.push(point(w[1], y));
        }
    }
    out
}

/// A scan's rays as line segments from the pose it carries to each return.
pub fn rays(s: &Scan) -> Vec<Point3> {
    let pose = SensorPose {
        x: s.sensor_x,
        z: s.sensor_z,
        pitch_rad: s.sensor_pitch,
    };
    let cam = Camera {
        pitch_rad: s.mount_pitch,
        ..Camera::default()
    };
    let mut out = Vec::new();
    for (a, r) in s.angles.iter().zip(&s.ranges) {
        if !r.is_finite() {
            continue;
        }
        let (dx, dz) = ray_direction(&pose, &cam, *a);
        out.push(point([pose.x, pose.z], 0.0));
        out.push(point([pose.x + r * dx, pose.z + r * dz], 0.0));
    }
    out
}

const IDENTITY: Quaternion = Quaternion {
    x: 0.0,
    y: 0.0,
    z: 0.0,
    w: 1.0,
};

const fn rgba(r: f64, g: f64, b: f64, a: f64) -> Color {
    Color { r, g, b, a }
}

const STANCE: Color = rgba(0.20, 0.50, 0.95, 1.0);
const SWING: Color = rgba(0.95, 0.55, 0.15, 1.0);
const TORSO: Color = rgba(0.85, 0.85, 0.85, 1.0);
const TRUTH: Color = rgba(1.0, 1.0, 1.0, 0.3);
const TRUE_GROUND: Color = rgba(0.45, 0.75, 0.35, 1.0);
const MAPPED_GROUND: Color = rgba(0.25, 0.85, 0.95, 1.0);
const FOOTHOLD: Color = rgba(0.95, 0.25, 0.75, 1.0);
const RAY: Color = rgba(1.0, 0.9, 0.2, 0.35);
const LABEL: Color = rgba(1.0, 1.0, 1.0, 1.0);

fn point(p: [f64; 2], y: f64) -> Point3 {
    Point3 {
        x: p[0],
        y,
        z: p[1],
    }
}

fn at(p: [f64; 2], y: f64) -> Pose {
    Pose {
        position: Some(Vector3 {
            x: p[0],
            y,
            z: p[1],
        }),
        orientation: Some(IDENTITY),
    }
}

fn sphere(p: [f64; 2], y: f64, d: f64, color: Color) -> SpherePrimitive {
    SpherePrimitive {
        pose: Some(at(p, y)),
        size: Some(Vector3 { x: d, y: d, z: d }),
        color: Some(color),
    }
}

fn line_list(points: Vec<Point3>, thickness: f64, color: Color) -> LinePrimitive {
    LinePrimitive {
        r#type: line_primitive::Type::LineList as i32,
        pose: Some(at([0.0, 0.0], 0.0)),
        thickness,
        scale_invariant: false,
        points,
        color: Some(color),
        ..Default::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use footfall_model::gait::starting_gait;
    use footfall_model::poincare::Settings;

    fn state_of(kind: ModelKind) -> (AnyWalker, FullState<f64>) {
        let (w, gait) = starting_gait(kind, 0.0, &Settings::default()).unwrap();
        let mut q = FullState::<f64>::zeros(w.chain().dof());
        w.unproject(&gait.x, &mut q).unwrap();
        (w, q)
    }

    #[test]
    fn the_links_run_from_the_stance_foot_through_the_hip_to_the_swing_foot() {
        for kind in [ModelKind::Cgw, ModelKind::FiveLink] {
            let (w, q) = state_of(kind);
            let l = links(&w, &q);
            let phi = &q.phi[..q.n];
            assert_eq!(l.stance[0], q.base, "{kind:?}");
            assert_eq!(l.hip, w.chain().joint(q.base, phi, w.hip_joint()));
            assert_eq!(*l.stance.last().unwrap(), l.hip);
            assert_eq!(l.swing[0], l.hip);
            assert_eq!(
                *l.swing.last().unwrap(),
                w.chain().end_effector(q.base, phi)
            );
            // on the section both feet are on the (flat) ground, the hip a leg's length up
            assert!(l.swing.last().unwrap()[1].abs() < 1e-9, "{kind:?}");
            assert!(l.hip[1] > 0.5, "{kind:?}");
        }
    }

    #[test]
    fn a_state_draws_the_walker_of_its_size_and_labels_it() {
        for kind in [ModelKind::Cgw, ModelKind::FiveLink] {
            let (w, q) = state_of(kind);
            let mut scene = Scene::new(Some(Terrain::flat()));
            let state = RobotState {
                step: 3,
                stance_x: q.base[0],
                stance_z: q.base[1],
                phi: q.phi[..q.n].to_vec(),
                dphi: vec![0.0; q.n],
                energy_j: 12.5,
                ..Default::default()
            };
            assert!(scene.on_input(&Input::State(state)));
            let u = scene.update(Timestamp::new(1, 0));
            let walker = u.entities.iter().find(|e| e.id == "walker").unwrap();
            let swing = &walker.lines[1].points;
            let foot = w.chain().end_effector(q.base, &q.phi[..q.n]);
            let last = swing.last().unwrap();
            assert_eq!((last.x, last.z), (foot[0], foot[1]), "{kind:?}");
            assert_eq!(walker.texts[0].text, "step 3  E = 12.50 J");
            let tf = scene.walker_transform(Timestamp::new(1, 0)).unwrap();
            let hip = w.chain().joint(q.base, &q.phi[..q.n], w.hip_joint());
            assert_eq!(tf.translation.unwrap().x, hip[0]);
        }
        // a state of another size (3 links) draws no walker and does not panic
        let mut scene = Scene::new(None);
        scene.on_input(&Input::State(RobotState {
            phi: vec![0.0; 3],
            dphi: vec![0.0; 3],
            ..Default::default()
        }));
        let u = scene.update(Timestamp::new(1, 0));
        assert!(u.entities.iter().all(|e| e.id != "walker"));
    }

    #[test]
    fn terrain_is_drawn_with_its_gaps_open() {
        let t = Terrain::new(
            "t",
            vec![[-1.0, 0.0], [2.0, 0.0], [2.0, 0.1], [3.0, 0.1], [6.0, 0.1]],
            vec![[4.0, 4.5]],
            0.0,
        )
        .unwrap();
        let seg = terrain_segments(&t, 0.0);
        assert_eq!(seg.len() % 2, 0);
        let pairs: Vec<_> = seg.chunks(2).map(|p| (p[0].x, p[1].x)).collect();
        // the vertical face at x = 2 is drawn, the gap [4, 4.5] is not
        assert!(pairs.contains(&(2.0, 2.0)), "{pairs:?}");
        assert!(
            pairs.contains(&(3.0, 4.0)) && pairs.contains(&(4.5, 6.0)),
            "{pairs:?}"
        );
        assert!(
            pairs.iter().all(|(a, b)| !(*a < 4.5 && *b > 4.0)),
            "{pairs:?}"
        );
    }

    #[test]
    fn rays_end_where_the_scan_returned() {
        let s = Scan {
            sensor_x: 1.0,
            sensor_z: 1.0,
            sensor_pitch: 0.0,
            mount_pitch: std::f64::consts::FRAC_PI_2,
            angles: vec![0.0, 0.1],
            ranges: vec![1.0, f64::INFINITY],
            ..Default::default()
        };
        let r = rays(&s);
        // one return, straight down 1 m; the ray with no return is not drawn
        assert_eq!(r.len(), 2);
        assert!(
            (r[1].x - 1.0).abs() < 1e-12 && r[1].z.abs() < 1e-12,
            "{r:?}"
        );
    }

    #[test]
    fn every_topic_is_validated() {
        for (topic, _, _) in footfall_msgs::TOPICS {
            assert!(decode_input(*topic, b"garbage").is_err(), "{topic:?}");
        }
        let bytes = footfall_msgs::encode(&PlannerStatus::default());
        assert!(matches!(
            decode_input(Topic::PlannerStatus, &bytes),
            Ok(Input::Other)
        ));
    }
}
