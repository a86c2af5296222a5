//! Random courses within a model's declared envelope (issue 11): the terrain nobody tuned for.
//!
//! The thesis claims the robot adapts online to unstructured terrain it only sees as it walks
//! (§1.1, §6.2). A [`Course`] is a terrain the walker has never seen, drawn from a seed: a flat
//! run-in as long as the range camera's first view, then obstacles of the kinds and sizes the
//! model's [`Envelope`] declares, each followed by enough flat ground to regain the gait, then a
//! flat run-out so that "reached the end" means every obstacle was crossed.
//!
//! The envelope is declared once per model, in [`Envelope::for_model`]; everything else (the
//! generator, `footfall course --envelope`, the campaign's size bins, the tests that every course
//! lies within it) reads it from there.
//!
//! Pure and deterministic: the same model and seed give the same course, bit for bit, on every
//! machine (ChaCha8 seeded from the seed).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::models::ModelKind;
use crate::terrain::Terrain;
use crate::terrain_cost::{CostCloud, DeriveParams};
use crate::ModelError;

/// What an obstacle is. `size` and `length` of an [`Obstacle`] mean, per kind:
///
/// | kind | size | length |
/// |---|---|---|
/// | `Gap` | width, m | – |
/// | `StepDown`, `StepUp` | height, m | – |
/// | `Box` | height, m | length along x, m |
/// | `Ramp` | slope down, rad | length along x, m |
/// | `CostBump` | peak terrain cost | σ of the Gaussian, m |
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ObstacleKind {
    /// An interval with no ground at all.
    Gap,
    /// A vertical face down to a lower level that continues.
    StepDown,
    /// A vertical face up to a higher level that continues.
    StepUp,
    /// A raised block, stepped onto or over.
    Box,
    /// A constant slope down, then level ground at the lower height.
    Ramp,
    /// A Gaussian band of extra terrain cost in the file's explicit `cost` (no geometry).
    CostBump,
}

impl ObstacleKind {
    pub fn name(self) -> &'static str {
        match self {
            ObstacleKind::Gap => "gap",
            ObstacleKind::StepDown => "step_down",
            ObstacleKind::StepUp => "step_up",
            ObstacleKind::Box => "box",
            ObstacleKind::Ramp => "ramp",
            ObstacleKind::CostBump => "cost_bump",
        }
    }

    /// How `size` is shown to people: (what it is, unit, factor from the stored value).
    pub fn size_display(self) -> (&'static str, &'static str, f64) {
        match self {
            ObstacleKind::Gap => ("width", "cm", 100.0),
            ObstacleKind::StepDown | ObstacleKind::StepUp | ObstacleKind::Box => {
                ("height", "cm", 100.0)
            }
            ObstacleKind::Ramp => ("slope", "deg", 180.0 / std::f64::consts::PI),
            ObstacleKind::CostBump => ("peak cost", "", 1.0),
        }
    }

    /// Whether it changes the ground (everything but a cost bump).
    pub fn is_geometric(self) -> bool {
        self != ObstacleKind::CostBump
    }
}

/// The sizes a model meets of one obstacle kind (inclusive ranges).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct KindRange {
    pub kind: ObstacleKind,
    /// `[min, max]` of [`Obstacle::size`].
    pub size: [f64; 2],
    /// `[min, max]` of [`Obstacle::length`]; `[0, 0]` for kinds without a length.
    pub length: [f64; 2],
}

/// The terrain a model is expected to walk over: obstacle kinds and sizes, how many per course
/// and how they are laid out. Declared once per model in [`Envelope::for_model`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Envelope {
    pub model: ModelKind,
    /// The obstacle kinds and their size ranges (cost bumps included).
    pub kinds: Vec<KindRange>,
    /// How many geometric obstacles (all but cost bumps) a course has, `[min, max]`.
    pub obstacles: [usize; 2],
    /// How many cost bumps a course has, `[min, max]`, placed anywhere after the run-in,
    /// independently of the geometric obstacles.
    pub cost_bumps: [usize; 2],
    /// The nominal step length of the model's starting gait on level ground, m (the unit of the
    /// spacings below).
    pub step_length_m: f64,
    /// No obstacle starts before this x, m: the walk starts with the stance foot at x = 0 and
    /// the range camera returns nothing beyond `Camera::default().range_max_m` (3.5 m) from a
    /// camera that sits less than 0.5 m ahead of the stance foot, so the first scan sees only
    /// flat ground (a test in `sim/tests` checks this from the sim's start state).
    pub first_obstacle_x_m: f64,
    /// Flat ground between one obstacle's end and the next one's start, in nominal steps,
    /// `[min, max]`: room to regain the gait.
    pub spacing_steps: [f64; 2],
    /// Flat ground after the last obstacle before the point the sim counts as the end, in
    /// nominal steps.
    pub runout_steps: f64,
    /// The sim ends a walk as "reached the end" when the stance foot passes this far before the
    /// terrain's last point, m (`footfall_bridge::sim_node`: `x_range().1 - 1.0`).
    pub end_margin_m: f64,
}

impl Envelope {
    /// The envelope of a walking model (issue 11); `None` for the NIP, which has no controller
    /// to walk a course.
    ///
    /// - CGW: gaps up to 10 cm, steps down up to 4 cm, ramps down to 4°, terrain-cost bumps
    ///   anywhere, several obstacles per course.
    /// - 5-link: boxes 2–5 cm high and 0.2–0.6 m long, steps up to 3 cm, steps down to 5 cm,
    ///   gaps up to 15 cm, two or more obstacles per course.
    ///
    /// ```
    /// use footfall_model::course::{Envelope, ObstacleKind};
    /// use footfall_model::ModelKind;
    /// let e = Envelope::for_model(ModelKind::Cgw).unwrap();
    /// let gap = e.range(ObstacleKind::Gap).unwrap();
    /// assert_eq!(gap.size[1], 0.10);
    /// assert!(Envelope::for_model(ModelKind::Nip).is_none());
    /// ```
    pub fn for_model(model: ModelKind) -> Option<Envelope> {
        let deg = std::f64::consts::PI / 180.0;
        let range = |kind, size, length| KindRange { kind, size, length };
        let none = [0.0, 0.0];
        match model {
            ModelKind::Nip => None,
            ModelKind::Cgw => Some(Envelope {
                model,
                kinds: vec![
                    range(ObstacleKind::Gap, [0.03, 0.10], none),
                    range(ObstacleKind::StepDown, [0.01, 0.04], none),
                    range(ObstacleKind::Ramp, [1.0 * deg, 4.0 * deg], [0.5, 1.5]),
                    range(ObstacleKind::CostBump, [0.5, 1.0], [0.03, 0.08]),
                ],
                obstacles: [3, 4],
                cost_bumps: [1, 2],
                step_length_m: 0.5347,
                first_obstacle_x_m: 4.5,
                spacing_steps: [4.0, 6.0],
                runout_steps: 3.0,
                end_margin_m: 1.0,
            }),
            ModelKind::FiveLink => Some(Envelope {
                model,
                kinds: vec![
                    range(ObstacleKind::Box, [0.02, 0.05], [0.2, 0.6]),
                    range(ObstacleKind::StepUp, [0.01, 0.03], none),
                    range(ObstacleKind::StepDown, [0.01, 0.05], none),
                    range(ObstacleKind::Gap, [0.03, 0.15], none),
                ],
                obstacles: [2, 4],
                cost_bumps: [0, 0],
                step_length_m: 0.3624,
                first_obstacle_x_m: 4.5,
                spacing_steps: [4.0, 6.0],
                runout_steps: 3.0,
                end_margin_m: 1.0,
            }),
        }
    }

    /// The size range of `kind`, if this model meets it.
    pub fn range(&self, kind: ObstacleKind) -> Option<&KindRange> {
        self.kinds.iter().find(|r| r.kind == kind)
    }

    /// Whether an obstacle lies within this envelope (its kind, size and length; its placement
    /// is checked by [`Course::check`]).
    pub fn admits(&self, o: &Obstacle) -> bool {
        let within = |v: f64, r: [f64; 2]| v >= r[0] && v <= r[1];
        self.range(o.kind)
            .is_some_and(|r| within(o.size, r.size) && within(o.length, r.length))
    }
}

/// One obstacle of a course.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Obstacle {
    pub kind: ObstacleKind,
    /// Where it starts and ends along x, m (equal for a step; `centre ± 2σ` for a cost bump).
    pub x0_m: f64,
    pub x1_m: f64,
    /// See [`ObstacleKind`].
    pub size: f64,
    /// See [`ObstacleKind`]; 0 where the kind has no length.
    pub length: f64,
}

/// A generated course.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Course {
    pub model: ModelKind,
    pub seed: u64,
    pub terrain: Terrain,
    /// The terrain as a terrain file; [`Terrain::from_toml_str`] gives back `terrain` exactly.
    #[serde(skip)]
    pub toml: String,
    /// Geometric obstacles in x order, then the cost bumps in x order.
    pub obstacles: Vec<Obstacle>,
    /// Where the sim ends the walk as "reached the end" (the terrain's last x − the envelope's
    /// end margin), m.
    pub end_x_m: f64,
    /// A step budget for the walk (`footfall sim --steps`): 1.5 times the nominal steps to the
    /// end, plus 5.
    pub steps: u64,
}

/// Draw a course for `model` from `seed`, within [`Envelope::for_model`].
///
/// ```
/// use footfall_model::{course, ModelKind, Terrain};
/// let c = course::generate(ModelKind::FiveLink, 7).unwrap();
/// assert_eq!(Terrain::from_toml_str(&c.toml).unwrap(), c.terrain);
/// assert!(c.obstacles.len() >= 2);
/// ```
pub fn generate(model: ModelKind, seed: u64) -> Result<Course, ModelError> {
    let env = Envelope::for_model(model).ok_or(ModelError::NoEnvelope(model.name()))?;
    // one stream per model, so the two models' courses of one seed are unrelated
    let salt: u64 = match model {
        ModelKind::Cgw => 0xc6,
        _ => 0x5f,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ salt);
    let step = env.step_length_m;
    let geometric: Vec<&KindRange> = env.kinds.iter().filter(|r| r.kind.is_geometric()).collect();
    let draw = |rng: &mut ChaCha8Rng, r: [f64; 2], round: fn(f64) -> f64| {
        if r[1] > r[0] {
            round(rng.gen_range(r[0]..=r[1])).clamp(r[0], r[1])
        } else {
            r[0]
        }
    };

    let mut profile: Vec<[f64; 2]> = vec![[-2.0, 0.0]];
    let mut gaps: Vec<[f64; 2]> = Vec::new();
    let mut obstacles: Vec<Obstacle> = Vec::new();
    let mut z = 0.0;
    let mut x = mm(env.first_obstacle_x_m + rng.gen_range(0.0..=step));
    let n = rng.gen_range(env.obstacles[0]..=env.obstacles[1]);
    for i in 0..n {
        if i > 0 {
            x = mm(x + step * rng.gen_range(env.spacing_steps[0]..=env.spacing_steps[1]));
        }
        let r = geometric[rng.gen_range(0..geometric.len())];
        let (size, length) = match r.kind {
            ObstacleKind::Ramp => (draw(&mut rng, r.size, mrad), draw(&mut rng, r.length, mm)),
            _ => (draw(&mut rng, r.size, mm), draw(&mut rng, r.length, mm)),
        };
        let x0 = x;
        match r.kind {
            ObstacleKind::Gap => {
                x = mm(x0 + size);
                gaps.push([x0, x]);
            }
            ObstacleKind::StepDown | ObstacleKind::StepUp => {
                profile.push([x0, z]);
                z = um(if r.kind == ObstacleKind::StepUp {
                    z + size
                } else {
                    z - size
                });
                profile.push([x0, z]);
            }
            ObstacleKind::Box => {
                x = mm(x0 + length);
                profile.extend([[x0, z], [x0, um(z + size)], [x, um(z + size)], [x, z]]);
            }
            ObstacleKind::Ramp => {
                profile.push([x0, z]);
                x = mm(x0 + length);
                z = um(z - (x - x0) * size.tan());
                profile.push([x, z]);
            }
            ObstacleKind::CostBump => unreachable!("cost bumps are not geometric"),
        }
        obstacles.push(Obstacle {
            kind: r.kind,
            x0_m: x0,
            x1_m: x,
            size,
            length,
        });
    }
    let end = mm(x + env.runout_steps * step + env.end_margin_m);
    profile.push([end, z]);
    let name = format!("{} course, seed {seed}", model.name());
    let mut terrain = Terrain::new(&name, profile, gaps, 0.0)?;
    let end_x_m = end - env.end_margin_m;

    // cost bumps anywhere after the run-in, on top of the cost derived from the profile (an
    // explicit cost replaces the derived one for whoever reads the file)
    if let Some(r) = env.range(ObstacleKind::CostBump) {
        let n = rng.gen_range(env.cost_bumps[0]..=env.cost_bumps[1]);
        let mut bumps: Vec<Obstacle> = (0..n)
            .map(|_| {
                let peak = draw(&mut rng, r.size, centi);
                let sigma = draw(&mut rng, r.length, mm);
                let centre = draw(
                    &mut rng,
                    [
                        mm(env.first_obstacle_x_m + 2.0 * sigma),
                        mm(end_x_m - 2.0 * sigma),
                    ],
                    mm,
                );
                Obstacle {
                    kind: ObstacleKind::CostBump,
                    x0_m: mm(centre - 2.0 * sigma),
                    x1_m: mm(centre + 2.0 * sigma),
                    size: peak,
                    length: sigma,
                }
            })
            .collect();
        bumps.sort_by(|a, b| a.x0_m.total_cmp(&b.x0_m));
        let (x0, x1) = terrain.x_range();
        let derived = CostCloud::from_terrain_in(&terrain, x0, x1, &DeriveParams::default());
        let cost = derived
            .points
            .iter()
            .map(|&[x, c]| {
                let bump: f64 = bumps
                    .iter()
                    .map(|b| {
                        let centre = 0.5 * (b.x0_m + b.x1_m);
                        b.size * (-0.5 * ((x - centre) / b.length).powi(2)).exp()
                    })
                    .sum();
                [mm(x), micro(c + bump)]
            })
            .collect();
        terrain.cost = Some(cost);
        obstacles.extend(bumps);
    }

    let toml = to_toml(&terrain, &obstacles, model, seed);
    let steps = (1.5 * end_x_m / step).ceil() as u64 + 5;
    Ok(Course {
        model,
        seed,
        terrain,
        toml,
        obstacles,
        end_x_m,
        steps,
    })
}

impl Course {
    /// Every way this course is outside its envelope, empty when it is within: kinds and sizes,
    /// counts, the flat run-in, the spacing and the run-out, and that the terrain is what the
    /// obstacle list says.
    pub fn check(&self) -> Vec<String> {
        let mut out = Vec::new();
        let Some(env) = Envelope::for_model(self.model) else {
            return vec![format!("no envelope for {}", self.model.name())];
        };
        let tol = 1e-9;
        let step = env.step_length_m;
        let geo: Vec<&Obstacle> = self
            .obstacles
            .iter()
            .filter(|o| o.kind.is_geometric())
            .collect();
        let bumps = self.obstacles.len() - geo.len();
        if geo.len() < env.obstacles[0] || geo.len() > env.obstacles[1] {
            out.push(format!(
                "{} obstacles, envelope {:?}",
                geo.len(),
                env.obstacles
            ));
        }
        if bumps < env.cost_bumps[0] || bumps > env.cost_bumps[1] {
            out.push(format!("{bumps} cost bumps, envelope {:?}", env.cost_bumps));
        }
        for o in &self.obstacles {
            if !env.admits(o) {
                out.push(format!("{o:?} is outside the envelope"));
            }
            if o.x0_m < env.first_obstacle_x_m - tol {
                out.push(format!("{o:?} starts within the camera's first view"));
            }
            if o.x1_m > self.end_x_m + tol && o.kind.is_geometric() {
                out.push(format!("{o:?} ends beyond the end at {}", self.end_x_m));
            }
        }
        for w in geo.windows(2) {
            let flat = w[1].x0_m - w[0].x1_m;
            if flat < env.spacing_steps[0] * step - 1e-3 {
                out.push(format!(
                    "only {flat:.3} m between {:?} and {:?}",
                    w[0].kind, w[1].kind
                ));
            }
        }
        if let Some(last) = geo.last() {
            if self.end_x_m - last.x1_m < env.runout_steps * step - 1e-3 {
                out.push(format!("run-out of {:.3} m", self.end_x_m - last.x1_m));
            }
        }
        // the terrain is the obstacle list: level before the first obstacle and between them,
        // each obstacle's height change as declared, no slope
        let t = &self.terrain;
        if t.slope != 0.0 {
            out.push(format!("slope {}", t.slope));
        }
        let mut level = 0.0;
        let mut from = t.x_range().0;
        for o in &geo {
            for x in sample(from, o.x0_m) {
                if (t.height(x) - level).abs() > tol || t.dzdx(x).abs() > tol {
                    out.push(format!("not level at x = {x} before {:?}", o.kind));
                    break;
                }
            }
            let after = o.x1_m + 1e-6;
            let change = t.height(after) - level;
            let (want, ok) = match o.kind {
                ObstacleKind::StepDown => (-o.size, true),
                ObstacleKind::StepUp => (o.size, true),
                ObstacleKind::Ramp => (-(o.x1_m - o.x0_m) * o.size.tan(), {
                    let mid = 0.5 * (o.x0_m + o.x1_m);
                    (t.dzdx(mid) + o.size.tan()).abs() < 1e-4
                }),
                ObstacleKind::Box => (0.0, {
                    let mid = 0.5 * (o.x0_m + o.x1_m);
                    (t.height(mid) - level - o.size).abs() < tol
                }),
                ObstacleKind::Gap => (0.0, t.gaps.iter().any(|g| g == &[o.x0_m, o.x1_m])),
                ObstacleKind::CostBump => (0.0, true),
            };
            if !ok || (change - want).abs() > 1e-5 {
                out.push(format!(
                    "{o:?}: the terrain does not match (height change {change})"
                ));
            }
            level = t.height(after);
            from = after;
        }
        for x in sample(from, t.x_range().1) {
            if (t.height(x) - level).abs() > tol {
                out.push(format!("run-out not level at x = {x}"));
                break;
            }
        }
        let geo_gaps = geo.iter().filter(|o| o.kind == ObstacleKind::Gap).count();
        if geo_gaps != t.gaps.len() {
            out.push(format!(
                "{} gaps in the terrain, {geo_gaps} listed",
                t.gaps.len()
            ));
        }
        out
    }
}

/// Points every 5 cm strictly inside (a, b), away from the ends.
fn sample(a: f64, b: f64) -> impl Iterator<Item = f64> {
    let n = ((b - a) / 0.05).floor().max(0.0) as usize;
    (1..n).map(move |i| a + 0.05 * i as f64)
}

fn round_to(v: f64, unit: f64) -> f64 {
    (v / unit).round() * unit
}
fn mm(v: f64) -> f64 {
    round_to(v, 1e-3)
}
fn um(v: f64) -> f64 {
    round_to(v, 1e-6)
}
fn mrad(v: f64) -> f64 {
    round_to(v, 1e-4)
}
fn centi(v: f64) -> f64 {
    round_to(v, 1e-2)
}
fn micro(v: f64) -> f64 {
    round_to(v, 1e-6)
}

/// The terrain file. Numbers are written with `{:?}`, the shortest text that reads back to the
/// same f64, so the file parses back to exactly `terrain`.
fn to_toml(terrain: &Terrain, obstacles: &[Obstacle], model: ModelKind, seed: u64) -> String {
    use std::fmt::Write;
    let pairs = |v: &[[f64; 2]], per_line: usize| {
        let mut s = String::from("[\n");
        for chunk in v.chunks(per_line) {
            let items: Vec<String> = chunk
                .iter()
                .map(|p| format!("[{:?}, {:?}]", p[0], p[1]))
                .collect();
            let _ = writeln!(s, "  {},", items.join(", "));
        }
        s.push(']');
        s
    };
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# A generated course: `footfall course --model {} --seed {seed}`.",
        model.name()
    );
    let _ = writeln!(s, "# Obstacles (x0 .. x1 m, size):");
    for o in obstacles {
        let (what, unit, k) = o.kind.size_display();
        let unit = if unit.is_empty() {
            String::new()
        } else {
            format!(" {unit}")
        };
        let length = if o.length > 0.0 {
            format!(", length {:.3} m", o.length)
        } else {
            String::new()
        };
        let _ = writeln!(
            s,
            "#   {:<9} {:>7.3} .. {:>7.3}  {what} {:.2}{unit}{length}",
            o.kind.name(),
            o.x0_m,
            o.x1_m,
            o.size * k
        );
    }
    let _ = writeln!(s, "name = {:?}", terrain.name);
    let _ = writeln!(s, "profile = {}", pairs(&terrain.profile, 4));
    if !terrain.gaps.is_empty() {
        let _ = writeln!(s, "gaps = {}", pairs(&terrain.gaps, 4));
    }
    if let Some(cost) = &terrain.cost {
        let _ = writeln!(
            s,
            "# the cost derived from the profile plus the cost bumps, every 1 cm"
        );
        let _ = writeln!(s, "cost = {}", pairs(cost, 6));
    }
    s
}
