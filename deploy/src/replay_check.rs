//! `footfall replay FILE --check-planner`: feed a recording's planner inputs (every
//! `robot/impact`, with the `terrain/map` and `terrain/cost` made from exactly the scans before
//! it) to a fresh planner, in order, and compare its plans with the recorded ones. A lockstep
//! session must match bit for bit (every number of x*, u*, K, footholds, energy, the iteration
//! count and the cost); a real-time one differs where a deadline cut a solve short.

use std::path::Path;

use anyhow::{bail, Context, Result};
use footfall_model::gait::starting_gait;
use footfall_model::poincare::{JacobianMethod, Settings};
use footfall_model::ModelKind;
use footfall_msgs::{decode, Impact, PlanMsg, TerrainCost, TerrainMap, Topic};
use footfall_planner::cycle::{perceived, plan_msg, MapHistory};
use footfall_planner::mpc::{Mpc, MpcSettings};
use footfall_planner::walk::WalkSettings;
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
    None
}

pub fn run(file: &Path) -> Result<CheckReport> {
    let rec = footfall_recorder::read_recording(file)
        .with_context(|| format!("reading {}", file.display()))?;
    let mut impacts: Vec<Impact> = Vec::new();
    let mut maps: Vec<TerrainMap> = Vec::new();
    let mut costs: Vec<TerrainCost> = Vec::new();
    let mut plans: Vec<PlanMsg> = Vec::new();
    for m in &rec.messages {
        match Topic::from_key(&m.topic) {
            Some(Topic::Impact) => impacts.extend(decode::<Impact>(&m.data).ok()),
            Some(Topic::Map) => maps.extend(decode::<TerrainMap>(&m.data).ok()),
            Some(Topic::Cost) => costs.extend(decode::<TerrainCost>(&m.data).ok()),
            Some(Topic::Plan) => plans.extend(decode::<PlanMsg>(&m.data).ok()),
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
    let kind: ModelKind = first
        .model
        .parse()
        .map_err(|e: String| anyhow::anyhow!("robot/impact names model `{}`: {e}", first.model))?;
    // the planner node's defaults (its configuration is not recorded)
    let (walker, gait) = starting_gait(kind, 0.0, &Settings::default())?;
    let bounds = WalkSettings::for_model(kind, 1, 0.0).bounds;
    let mut mpc = Mpc::new(
        walker,
        gait,
        MpcSettings {
            steps: horizon,
            method: JacobianMethod::Analytic,
            ..MpcSettings::default()
        },
    );
    // every map of the session (the node keeps only the newest few hundred, which is all a
    // touchdown ever needs while walking)
    let history = MapHistory {
        map: maps.into(),
        cost: costs.into(),
    };
    let mut checks = Vec::new();
    for imp in &impacts {
        let (map, cost) = match history.exact(imp.last_scan_seq) {
            Some((m, c)) => (Some(m.clone()), Some(c.clone())),
            None => (None, None),
        };
        let mut warnings = Vec::new();
        let (terrain, cloud) = perceived(&map, &cost, 0.0, &mut warnings);
        let Ok(r) = mpc.replan(imp.step, &imp.x, &imp.u, terrain, &cloud, None) else {
            continue;
        };
        let ours = plan_msg(&r, mpc.walker(), imp.step, &bounds, 0.0);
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
        model: kind.name().into(),
        horizon,
        impacts: impacts.len(),
        recorded_plans: plans.len(),
        compared: checks.len(),
        identical: checks.iter().filter(|c| c.matches).count(),
        checks,
    })
}

pub fn render(r: &CheckReport) -> String {
    let mut s = format!(
        "{}: {} impacts, {} recorded plans ({}, horizon {})\n",
        r.file, r.impacts, r.recorded_plans, r.model, r.horizon
    );
    for c in &r.checks {
        s.push_str(&format!(
            "  impact {:>3}: {}\n",
            c.impact,
            match &c.difference {
                None => "identical".to_string(),
                Some(d) => format!("differs: {d}"),
            }
        ));
    }
    s.push_str(&format!(
        "{} of {} replanned plans identical to the recorded ones\n",
        r.identical, r.compared
    ));
    s
}
