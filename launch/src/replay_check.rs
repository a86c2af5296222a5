//! Replanning a recording (`footfall replay FILE --check-planner`): feed a recording's planner inputs (every
//! `robot/impact`, with the `terrain/map` and `terrain/cost` made from exactly the scans before
//! it) to a fresh planner, in order, and compare its plans with the recorded ones. A lockstep
//! session must match bit for bit (every number of x*, u*, K, footholds, energy, the iteration
//! count and the cost); a real-time one differs where a deadline cut a solve short.
//!
//! The fresh planner runs with the configuration the recorded planner announced on `config`
//! (model, slope, horizon, iterations, gap margin); only a recording without one (made before
//! nodes announced their configuration) falls back to the planner's defaults with the horizon of
//! the recorded plans, and the report says so.

use std::path::Path;

use anyhow::{bail, Context, Result};
use footfall_msgs::{decode, Clock, Impact, NodeConfig, PlanMsg, TerrainCost, TerrainMap, Topic};
use footfall_planner_node::{MapHistory, PlannerConfig, PlannerNode};
use serde::Serialize;

#[derive(Debug, Clone, Serialize)]
pub struct PlanCheck {
    pub impact: u64,
    pub matches: bool,
    /// The first field that differs, with both values.
    pub difference: Option<String>,
}

#[derive(Debug, Clone, Serialize)]
pub struct CheckReport {
    pub file: String,
    pub model: String,
    pub horizon: usize,
    /// `recorded` (the planner's announced configuration) or `defaults`.
    pub config_source: String,
    pub impacts: usize,
    pub recorded_plans: usize,
    pub compared: usize,
    pub identical: usize,
    pub checks: Vec<PlanCheck>,
}

fn first_difference(a: &PlanMsg, b: &PlanMsg) -> Option<String> {
    let vecs: [(&str, &Vec<f64>, &Vec<f64>); 7] = [
        ("x", &a.x, &b.x),
        ("u", &a.u, &b.u),
        ("k", &a.k, &b.k),
        ("footholds", &a.footholds, &b.footholds),
        ("energy", &a.energy, &b.energy),
        ("u_min", &a.u_min, &b.u_min),
        ("u_max", &a.u_max, &b.u_max),
    ];
    if a.first_step != b.first_step {
        return Some(format!("first_step {} vs {}", a.first_step, b.first_step));
    }
    for (name, x, y) in vecs {
        if x.len() != y.len() {
            return Some(format!("{name}: {} vs {} values", x.len(), y.len()));
        }
        if let Some(i) = (0..x.len()).find(|&i| x[i].to_bits() != y[i].to_bits()) {
            return Some(format!("{name}[{i}]: {:e} vs {:e}", x[i], y[i]));
        }
    }
    if a.iterations != b.iterations {
        return Some(format!("iterations {} vs {}", a.iterations, b.iterations));
    }
    if a.cost.to_bits() != b.cost.to_bits() {
        return Some(format!("cost {:e} vs {:e}", a.cost, b.cost));
    }
    if a.status != b.status {
        return Some(format!("status {} vs {}", a.status, b.status));
    }
    // a plan recorded before plans carried the curve of capture has none to compare
    if !b.placement.is_empty() {
        if a.placement != b.placement {
            return Some(format!("placement {:?} vs {:?}", a.placement, b.placement));
        }
        let (x, y) = (&a.capture_energy, &b.capture_energy);
        if x.len() != y.len() {
            return Some(format!("capture_energy: {} vs {} values", x.len(), y.len()));
        }
        if let Some(i) = (0..x.len()).find(|&i| x[i].to_bits() != y[i].to_bits()) {
            return Some(format!("capture_energy[{i}]: {:e} vs {:e}", x[i], y[i]));
        }
    }
    None
}

pub fn run(file: &Path) -> Result<CheckReport> {
    let rec = footfall_recorder::read_recording(file)
        .with_context(|| format!("reading {}", file.display()))?;
    let mut impacts: Vec<Impact> = Vec::new();
    let mut maps: Vec<TerrainMap> = Vec::new();
    let mut costs: Vec<TerrainCost> = Vec::new();
    let mut plans: Vec<PlanMsg> = Vec::new();
    let mut recorded_config: Option<PlannerConfig> = None;
    for m in &rec.messages {
        match Topic::from_key(&m.topic) {
            Some(Topic::Impact) => impacts.extend(decode::<Impact>(&m.data).ok()),
            Some(Topic::Map) => maps.extend(decode::<TerrainMap>(&m.data).ok()),
            Some(Topic::Cost) => costs.extend(decode::<TerrainCost>(&m.data).ok()),
            Some(Topic::Plan) => plans.extend(decode::<PlanMsg>(&rec.payload(m)).ok()),
            Some(Topic::Config) => {
                if let Ok(c) = decode::<NodeConfig>(&m.data) {
                    if c.node == "planner" {
                        let cfg = serde_json::from_str(&c.json).with_context(|| {
                            format!("the recorded planner configuration: {}", c.json)
                        })?;
                        recorded_config = Some(cfg);
                    }
                }
            }
            _ => {}
        }
    }
    let Some(first) = impacts.first() else {
        bail!(
            "{} holds no robot/impact: nothing to plan from",
            file.display()
        );
    };
    let Some(horizon) = plans.first().map(|p| p.steps()) else {
        bail!("{} holds no plan to compare with", file.display());
    };
    let (mut cfg, config_source) = match recorded_config {
        Some(c) => (c, "recorded"),
        None => (
            PlannerConfig {
                model: first.model.clone(),
                steps: horizon,
                ..PlannerConfig::default()
            },
            "defaults",
        ),
    };
    // the solve runs to completion: a lockstep recording matches bit for bit, a real-time one
    // shows where its deadlines cut solves short
    cfg.clock = Clock::Lockstep;
    let mut planner = PlannerNode::new(cfg.clone())
        .with_context(|| format!("a planner for the recorded model `{}`", first.model))?;
    // every map of the session (the node keeps only the newest few hundred, which is all a
    // touchdown ever needs while walking)
    let history = MapHistory {
        map: maps.into(),
        cost: costs.into(),
    };
    let mut checks = Vec::new();
    for imp in &impacts {
        let (map, cost) = history.exact(imp.last_scan_seq).unzip();
        let Some(ours) = planner.on_impact(imp, map, cost, Vec::new()).plan else {
            continue;
        };
        let Some(theirs) = plans.iter().find(|p| p.based_on_impact == imp.step) else {
            continue;
        };
        let difference = first_difference(&ours, theirs);
        checks.push(PlanCheck {
            impact: imp.step,
            matches: difference.is_none(),
            difference,
        });
    }
    Ok(CheckReport {
        file: file.display().to_string(),
        model: planner.kind().name().into(),
        horizon: cfg.steps,
        config_source: config_source.into(),
        impacts: impacts.len(),
        recorded_plans: plans.len(),
        compared: checks.len(),
        identical: checks.iter().filter(|c| c.matches).count(),
        checks,
    })
}
