//! Terrain: the ground a biped walks on, loaded from a TOML terrain file.
//!
//! The walking plane has x in the walking direction and z up, in metres. A terrain is a polyline
//! height profile (a repeated x makes a vertical face), optional gaps with no ground at all, and
//! an optional constant slope added to the profile (positive downhill in +x).
//!
//! Two parts of the thesis read this module:
//!
//! * §4.1.1: the impact guard φ of (4.8) is the swing foot's vertical clearance above the ground,
//!   [`Terrain::clearance`]. It is evaluated inside the ODE integrator's event function, so
//!   [`Terrain::height`], [`Terrain::dzdx`], [`Terrain::ground`] and [`Terrain::clearance`] never
//!   allocate and cost O(log n) in the number of profile points. [`Terrain::kinks`] lists the x
//!   where the height is not differentiable, for event location that must not step across them.
//! * §4.2: the terrain cost. A file may give it explicitly as an `[x, cost]` point cloud
//!   ([`Terrain::cost`]); when absent it is derived from the profile (edges, corners, height
//!   changes and gaps cost more) by the cost code, not here.
//!
//! File format (unknown keys are an error that names the key):
//!
//! ```toml
//! name = "two boxes"
//! # polyline of [x, z] points with x non-decreasing; repeat an x for a vertical face
//! profile = [[-2.0, 0.0], [1.5, 0.0], [1.5, 0.06], [1.8, 0.06], [1.8, 0.0], [12.0, 0.0]]
//! # optional: intervals [x0, x1] with no ground at all (a foot there falls through)
//! gaps = [[4.0, 4.25]]
//! # optional: a constant slope in radians added to the profile, positive downhill in +x
//! slope = 0.0
//! # optional: an explicit terrain-cost point cloud [[x, cost], ...]
//! cost = [[0.0, 0.0], [2.0, 1.0]]
//! ```
//!
//! Parsing is from `&str` only; bad input gives a [`TerrainError`], never a panic.

use std::collections::BTreeMap;
use std::fmt;

use serde::de::{self, Deserializer, IgnoredAny, SeqAccess, Visitor};
use serde::Deserialize;

/// The top-level keys a terrain file may contain, in the order the error message lists them.
const KEYS: [&str; 5] = ["name", "profile", "gaps", "slope", "cost"];

/// Largest accepted |slope| in radians (exclusive): steeper is almost surely a unit mistake.
pub const MAX_SLOPE: f64 = 1.0;

/// Why a terrain file was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TerrainError {
    /// The text is not valid TOML; the message (from `toml`) includes the line and column.
    #[error("terrain file: {}", .0.to_string().trim_end())]
    Syntax(#[source] toml::de::Error),
    /// A top-level key that is not one of `name`, `profile`, `gaps`, `slope`, `cost`.
    #[error("terrain file: unknown key `{0}` (expected one of name, profile, gaps, slope, cost)")]
    UnknownKey(String),
    /// A value of the wrong type or with a bad value; `key` names the key and, for arrays, the
    /// index (e.g. `profile[3]`).
    #[error("terrain file: `{key}`: {reason}")]
    Invalid { key: String, reason: String },
}

/// A validated terrain. Construct it with [`Terrain::from_toml_str`], [`Terrain::flat`] or
/// [`Terrain::sloped`]; the query methods never panic, even on a hand-built invalid value.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Terrain {
    /// Free-form name; "unnamed" when the file has none.
    pub name: String,
    /// Polyline of `[x, z]` points: at least 2, finite, x non-decreasing, at most two points per
    /// x (one vertical face).
    pub profile: Vec<[f64; 2]>,
    /// Intervals `[x0, x1]` with no ground: finite, x0 < x1, sorted and non-overlapping
    /// (touching is allowed).
    pub gaps: Vec<[f64; 2]>,
    /// Constant slope in radians added to the profile, positive downhill in +x; finite with
    /// |slope| < 1 rad.
    pub slope: f64,
    /// Explicit terrain-cost point cloud `[x, cost]`: non-empty, finite, x non-decreasing,
    /// cost >= 0. `None` means "derive the cost from the profile".
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cost: Option<Vec<[f64; 2]>>,
}

/// What a foot finds at a given x.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Ground {
    /// Solid ground at height `z` with local slope `dzdx` (derivative of height wrt x, including
    /// the global slope term).
    Solid { z: f64, dzdx: f64 },
    /// x lies strictly inside a gap [x0, x1]; `lip_z` is the lower of the two lip heights
    /// (ground height at x0 and at x1).
    Gap { x0: f64, x1: f64, lip_z: f64 },
}

impl Terrain {
    /// Parse and validate a terrain file.
    pub fn from_toml_str(text: &str) -> Result<Terrain, TerrainError> {
        let table: toml::Table = text.parse().map_err(TerrainError::Syntax)?;
        if let Some(key) = table.keys().find(|k| !KEYS.contains(&k.as_str())) {
            return Err(TerrainError::UnknownKey(key.clone()));
        }
        let raw: RawTerrain = toml::from_str(text).map_err(|e| type_error(text, &table, &e))?;

        let profile = match raw.profile {
            Some(points) => pairs(points),
            None => return Err(invalid("profile", "missing (a terrain needs a profile)")),
        };
        validate_profile(&profile)?;
        let gaps = pairs(raw.gaps.unwrap_or_default());
        validate_gaps(&gaps)?;
        let slope = raw.slope.unwrap_or(0.0);
        validate_slope(slope)?;
        let cost = raw.cost.map(pairs);
        if let Some(cost) = &cost {
            validate_cost(cost)?;
        }
        Ok(Terrain {
            name: raw.name.unwrap_or_else(|| "unnamed".into()),
            profile,
            gaps,
            slope,
            cost,
        })
    }

    /// A terrain built in code (from a perceived elevation map, say), validated like a file.
    pub fn new(
        name: &str,
        profile: Vec<[f64; 2]>,
        gaps: Vec<[f64; 2]>,
        slope: f64,
    ) -> Result<Terrain, TerrainError> {
        validate_profile(&profile)?;
        validate_gaps(&gaps)?;
        validate_slope(slope)?;
        Ok(Terrain {
            name: name.into(),
            profile,
            gaps,
            slope,
            cost: None,
        })
    }

    /// Infinite flat ground at z = 0 (profile `[[-1e6, 0], [1e6, 0]]`), name "flat".
    pub fn flat() -> Terrain {
        Terrain {
            name: "flat".into(),
            profile: vec![[-1e6, 0.0], [1e6, 0.0]],
            gaps: Vec::new(),
            slope: 0.0,
            cost: None,
        }
    }

    /// Flat profile plus a constant slope (radians, positive downhill in +x), name "slope".
    /// The slope is not validated here; keep |slope| < 1 rad as a file would have to.
    pub fn sloped(slope: f64) -> Terrain {
        Terrain {
            name: "slope".into(),
            slope,
            ..Terrain::flat()
        }
    }

    /// Height of the profile plus the slope term at x, ignoring gaps:
    /// z(x) = profile(x) - x * tan(slope).
    ///
    /// Beyond the ends the profile continues horizontally at its end heights (the slope term
    /// still applies). At a vertical face (repeated x) the height at exactly that x is the higher
    /// of the two; just left / right use their side.
    pub fn height(&self, x: f64) -> f64 {
        self.profile_height(x) - x * self.slope.tan()
    }

    /// d height / dx at x: piecewise constant from the polyline, plus -tan(slope). At a vertex
    /// (in particular a vertical face) the segment to the right is used; beyond the ends the
    /// profile part is 0.
    pub fn dzdx(&self, x: f64) -> f64 {
        let p = &self.profile;
        // First point strictly right of x: the segment to the right of x is (hi - 1, hi).
        let hi = p.partition_point(|q| q[0] <= x);
        let local = if hi == 0 || hi >= p.len() {
            0.0
        } else {
            let (a, b) = (p[hi - 1], p[hi]);
            (b[1] - a[1]) / (b[0] - a[0])
        };
        local - self.slope.tan()
    }

    /// Ground at x, accounting for gaps ([`Ground::Gap`] when x0 < x < x1 for some gap).
    pub fn ground(&self, x: f64) -> Ground {
        match self.gap_at(x) {
            Some([x0, x1]) => Ground::Gap {
                x0,
                x1,
                lip_z: self.height(x0).min(self.height(x1)),
            },
            None => Ground::Solid {
                z: self.height(x),
                dzdx: self.dzdx(x),
            },
        }
    }

    /// Signed vertical clearance of a point above the ground: z - height(x). In a gap returns
    /// `f64::INFINITY` (there is nothing to hit).
    pub fn clearance(&self, x: f64, z: f64) -> f64 {
        match self.gap_at(x) {
            Some(_) => f64::INFINITY,
            None => z - self.height(x),
        }
    }

    /// `(first, last)`: the x of the profile's first point and of its last point (the end of
    /// the course). `(0.0, 0.0)` for an (invalid) empty profile.
    pub fn x_range(&self) -> (f64, f64) {
        match (self.profile.first(), self.profile.last()) {
            (Some(first), Some(last)) => (first[0], last[0]),
            _ => (0.0, 0.0),
        }
    }

    /// The x positions of vertical faces and slope breaks: the polyline vertices excluding the
    /// first and last point, in increasing order, each x once (a face's two points give one x).
    /// These are where the height is not differentiable.
    pub fn kinks(&self) -> Vec<f64> {
        let n = self.profile.len();
        let mut out: Vec<f64> = Vec::new();
        if n > 2 {
            for q in &self.profile[1..n - 1] {
                if out.last() != Some(&q[0]) {
                    out.push(q[0]);
                }
            }
        }
        out
    }

    /// The ground over [x0, x1] as polylines to draw, one per stretch between gaps: 800
    /// samples and the kinks (a face drawn vertical, a slope break sharp).
    pub fn outline(&self, x0: f64, x1: f64) -> Vec<Vec<(f64, f64)>> {
        let mut xs: Vec<f64> = (0..=800)
            .map(|i| x0 + (x1 - x0) * i as f64 / 800.0)
            .collect();
        for k in self.kinks() {
            if k > x0 && k < x1 {
                xs.extend([k - 1e-9, k, k + 1e-9]);
            }
        }
        xs.sort_by(f64::total_cmp);
        let mut runs: Vec<Vec<(f64, f64)>> = vec![vec![]];
        for x in xs {
            match (self.ground(x), runs.last_mut()) {
                (Ground::Solid { z, .. }, Some(run)) => run.push((x, z)),
                (Ground::Gap { .. }, Some(run)) if !run.is_empty() => runs.push(vec![]),
                _ => {}
            }
        }
        runs.retain(|r| !r.is_empty());
        runs
    }

    /// The vertical face (a repeated x of the profile with two heights) nearest to `x` within
    /// `margin`, if any.
    pub fn face_within(&self, x: f64, margin: f64) -> Option<f64> {
        self.profile
            .windows(2)
            .filter(|w| w[0][0] == w[1][0] && w[0][1] != w[1][1])
            .map(|w| w[0][0])
            .filter(|f| (x - f).abs() <= margin)
            .min_by(|a, b| (x - a).abs().total_cmp(&(x - b).abs()))
    }

    /// Profile height at x without the slope term (see [`Terrain::height`]).
    fn profile_height(&self, x: f64) -> f64 {
        let p = &self.profile;
        let (Some(first), Some(last)) = (p.first(), p.last()) else {
            return 0.0;
        };
        let lo = p.partition_point(|q| q[0] < x); // first point with q.x >= x
        let hi = p.partition_point(|q| q[0] <= x); // first point with q.x > x
        if lo < hi {
            // One vertex at x, or the two ends of a vertical face: take the higher.
            return p[lo..hi].iter().fold(f64::NEG_INFINITY, |m, q| m.max(q[1]));
        }
        if lo == 0 {
            return first[1];
        }
        if lo >= p.len() {
            return last[1];
        }
        let (a, b) = (p[lo - 1], p[lo]);
        a[1] + (b[1] - a[1]) * (x - a[0]) / (b[0] - a[0])
    }

    /// The gap with x0 < x < x1, if any.
    fn gap_at(&self, x: f64) -> Option<[f64; 2]> {
        // Gaps are sorted and disjoint: only the last gap starting left of x can contain it.
        let i = self.gaps.partition_point(|g| g[0] < x);
        let g = *self.gaps.get(i.checked_sub(1)?)?;
        (x < g[1]).then_some(g)
    }
}

/// The file as deserialized, before validation.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTerrain {
    name: Option<String>,
    profile: Option<Vec<Pair>>,
    gaps: Option<Vec<Pair>>,
    slope: Option<f64>,
    cost: Option<Vec<Pair>>,
}

/// Exactly two numbers. (Deserializing `[f64; 2]` directly would silently drop extra elements.)
#[derive(Clone, Copy)]
struct Pair([f64; 2]);

impl<'de> Deserialize<'de> for Pair {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Pair, D::Error> {
        struct PairVisitor;
        impl<'de> Visitor<'de> for PairVisitor {
            type Value = Pair;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an array of two numbers")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Pair, A::Error> {
                let a = seq
                    .next_element::<f64>()?
                    .ok_or_else(|| de::Error::invalid_length(0, &self))?;
                let b = seq
                    .next_element::<f64>()?
                    .ok_or_else(|| de::Error::invalid_length(1, &self))?;
                let mut len = 2;
                while seq.next_element::<IgnoredAny>()?.is_some() {
                    len += 1;
                }
                if len != 2 {
                    return Err(de::Error::invalid_length(len, &self));
                }
                Ok(Pair([a, b]))
            }
        }
        deserializer.deserialize_seq(PairVisitor)
    }
}

fn pairs(points: Vec<Pair>) -> Vec<[f64; 2]> {
    points.into_iter().map(|p| p.0).collect()
}

fn invalid(key: impl Into<String>, reason: impl Into<String>) -> TerrainError {
    TerrainError::Invalid {
        key: key.into(),
        reason: reason.into(),
    }
}

/// Turn a typed-deserialization error (the TOML is valid, a value has the wrong type or shape)
/// into [`TerrainError::Invalid`] naming the key (and array index), keeping toml's message and
/// its line and column.
fn type_error(text: &str, table: &toml::Table, err: &toml::de::Error) -> TerrainError {
    let at = err.span().map(|s| s.start);
    // The key whose value contains the error position; else the first key whose value alone
    // fails to deserialize.
    let spanned = toml::from_str::<BTreeMap<String, toml::Spanned<toml::Value>>>(text).ok();
    let by_span = at.zip(spanned.as_ref()).and_then(|(at, spanned)| {
        spanned
            .iter()
            .find(|(_, v)| v.span().contains(&at))
            .map(|(k, _)| k.as_str())
    });
    let key = by_span.or_else(|| {
        KEYS.into_iter()
            .find(|k| table.get(*k).is_some_and(|v| !type_ok(k, v)))
    });
    let Some(key) = key else {
        return TerrainError::Syntax(err.clone());
    };
    // For an array of pairs, name the first element that is not a pair.
    let index = match table.get(key) {
        Some(toml::Value::Array(items)) if matches!(key, "profile" | "gaps" | "cost") => items
            .iter()
            .position(|item| Pair::deserialize(item.clone()).is_err()),
        _ => None,
    };
    let key = match index {
        Some(i) => format!("{key}[{i}]"),
        None => key.to_string(),
    };
    let message = err.message();
    let reason = match at.and_then(|at| line_column(text, at)) {
        Some((line, column)) => format!("{message} (line {line}, column {column})"),
        None => message.to_string(),
    };
    TerrainError::Invalid { key, reason }
}

/// Whether `value` deserializes as the type of top-level key `key`.
fn type_ok(key: &str, value: &toml::Value) -> bool {
    let value = value.clone();
    match key {
        "name" => String::deserialize(value).is_ok(),
        "slope" => f64::deserialize(value).is_ok(),
        "profile" | "gaps" | "cost" => Vec::<Pair>::deserialize(value).is_ok(),
        _ => true,
    }
}

/// 1-based line and column (in characters) of byte offset `at` in `text`.
fn line_column(text: &str, at: usize) -> Option<(usize, usize)> {
    let before = text.get(..at)?;
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = before.get(line_start..)?.chars().count() + 1;
    Some((line, column))
}

fn validate_profile(profile: &[[f64; 2]]) -> Result<(), TerrainError> {
    if profile.len() < 2 {
        return Err(invalid(
            "profile",
            format!("needs at least 2 points, got {}", profile.len()),
        ));
    }
    for (i, &[x, z]) in profile.iter().enumerate() {
        let key = || format!("profile[{i}]");
        if !(x.is_finite() && z.is_finite()) {
            return Err(invalid(
                key(),
                format!("numbers must be finite, got [{x}, {z}]"),
            ));
        }
        if i >= 1 {
            let prev = profile[i - 1][0];
            if x < prev {
                return Err(invalid(key(), format!("x decreases ({x} after {prev})")));
            }
            if i >= 2 && x == prev && x == profile[i - 2][0] {
                return Err(invalid(
                    key(),
                    format!(
                        "a third point at x = {x} (at most two points per x: one vertical face)"
                    ),
                ));
            }
        }
    }
    Ok(())
}

fn validate_gaps(gaps: &[[f64; 2]]) -> Result<(), TerrainError> {
    for (i, &[x0, x1]) in gaps.iter().enumerate() {
        let key = || format!("gaps[{i}]");
        if !(x0.is_finite() && x1.is_finite()) {
            return Err(invalid(
                key(),
                format!("numbers must be finite, got [{x0}, {x1}]"),
            ));
        }
        if x0 >= x1 {
            return Err(invalid(
                key(),
                format!("x0 must be less than x1, got [{x0}, {x1}]"),
            ));
        }
        if i >= 1 {
            let prev_end = gaps[i - 1][1];
            if x0 < prev_end {
                return Err(invalid(
                    key(),
                    format!(
                        "starts at {x0}, before the previous gap ends at {prev_end} \
                         (gaps must be sorted and non-overlapping)"
                    ),
                ));
            }
        }
    }
    Ok(())
}

fn validate_slope(slope: f64) -> Result<(), TerrainError> {
    if !slope.is_finite() {
        return Err(invalid("slope", format!("must be finite, got {slope}")));
    }
    if slope.abs() >= MAX_SLOPE {
        return Err(invalid(
            "slope",
            format!("{slope} rad is unreasonably steep (|slope| must be below {MAX_SLOPE} rad)"),
        ));
    }
    Ok(())
}

fn validate_cost(cost: &[[f64; 2]]) -> Result<(), TerrainError> {
    if cost.is_empty() {
        return Err(invalid(
            "cost",
            "needs at least one [x, cost] point (leave `cost` out to derive it from the profile)",
        ));
    }
    for (i, &[x, c]) in cost.iter().enumerate() {
        let key = || format!("cost[{i}]");
        if !(x.is_finite() && c.is_finite()) {
            return Err(invalid(
                key(),
                format!("numbers must be finite, got [{x}, {c}]"),
            ));
        }
        if c < 0.0 {
            return Err(invalid(key(), format!("cost must be >= 0, got {c}")));
        }
        if i >= 1 {
            let prev = cost[i - 1][0];
            if x < prev {
                return Err(invalid(key(), format!("x decreases ({x} after {prev})")));
            }
        }
    }
    Ok(())
}
