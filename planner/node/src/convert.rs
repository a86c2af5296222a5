//! Between messages and the planner library: the terrain and cost a map message describes (and
//! the history of maps a lockstep touchdown picks from), and the `plan` message of a
//! receding-horizon update.

use footfall_model::terrain::Terrain;
use footfall_model::Walker;
use footfall_msgs::{PlanMsg, TerrainCost, TerrainMap};

use footfall_planner::mpc::{Placement, Replan};
use footfall_planner::seed::SeedPhase;
use footfall_planner::terrain_cost::{CostCloud, DeriveParams};
use footfall_planner::{Bounds, Status};

/// The maps and costs received lately, oldest first.
#[derive(Default)]
pub struct MapHistory {
    pub map: std::collections::VecDeque<TerrainMap>,
    pub cost: std::collections::VecDeque<TerrainCost>,
}

impl MapHistory {
    pub const DEPTH: usize = 256;

    /// Take every map and cost waiting on the subscribers.
    pub fn pull(
        &mut self,
        maps: impl IntoIterator<Item = TerrainMap>,
        costs: impl IntoIterator<Item = TerrainCost>,
    ) {
        for m in maps {
            if self.map.len() == Self::DEPTH {
                self.map.pop_front();
            }
            self.map.push_back(m);
        }
        for c in costs {
            if self.cost.len() == Self::DEPTH {
                self.cost.pop_front();
            }
            self.cost.push_back(c);
        }
    }

    /// The map and cost made from scan `seq` and everything before it.
    pub fn exact(&self, seq: u64) -> Option<(&TerrainMap, &TerrainCost)> {
        let m = self.map.iter().rev().find(|m| m.last_scan_seq == seq)?;
        let c = self.cost.iter().rev().find(|c| c.last_scan_seq == seq)?;
        Some((m, c))
    }
}

/// The terrain and cost as perceived: the mapped profile, or flat ground before any map.
pub fn perceived(
    map: Option<&TerrainMap>,
    cost: Option<&TerrainCost>,
    slope: f64,
    warnings: &mut Vec<String>,
) -> (Terrain, CostCloud) {
    let prior = if slope == 0.0 {
        Terrain::flat()
    } else {
        Terrain::sloped(slope)
    };
    let terrain = match map {
        Some(m) if m.profile_x.len() >= 2 => {
            match Terrain::new("perceived", m.profile_points(), m.gap_intervals(), 0.0) {
                Ok(t) => t,
                Err(e) => {
                    warnings.push(format!("unusable map ({e}); planning on the prior"));
                    prior
                }
            }
        }
        _ => prior,
    };
    let cloud = match cost {
        Some(c) if !c.x.is_empty() => {
            match CostCloud::from_points(c.x.iter().zip(&c.cost).map(|(x, v)| [*x, *v]).collect()) {
                Ok(cl) => cl,
                Err(e) => {
                    warnings.push(format!("unusable terrain cost ({e}); derived from the map"));
                    CostCloud::from_terrain(&terrain, &DeriveParams::default())
                }
            }
        }
        _ => CostCloud::from_terrain(&terrain, &DeriveParams::default()),
    };
    (terrain, cloud)
}

/// The `plan` message of a receding-horizon update made from touchdown `based_on`; `walker` on
/// the terrain the plan was made on (the energies are measured on it).
pub fn plan_msg(
    r: &Replan,
    walker: &footfall_model::AnyWalker,
    based_on: u64,
    bounds: &Bounds,
    solve: f64,
) -> PlanMsg {
    let p = &r.plan;
    let n = p.u.len();
    let nx = walker.nx();
    let nu = walker.nu();
    let x0 = p.x[0].clone();
    let mut msg = PlanMsg {
        first_step: r.first_step,
        based_on_impact: based_on,
        nx: nx as u32,
        nu: nu as u32,
        u_min: bounds.lower.iter().copied().collect(),
        u_max: bounds.upper.iter().copied().collect(),
        iterations: p.iterations() as u32,
        // an infeasible seed has no cost: 0 on the wire, where numbers must be finite
        cost: if p.cost.is_finite() { p.cost } else { 0.0 },
        solve_time_s: solve,
        status: match &p.status {
            // no steps: nothing walks, the robot stops
            _ if n == 0 => "stop".into(),
            // an infeasible plan still goes out: it is the seed, with no feedback
            Status::Infeasible(_) => "seed".into(),
            s => s.to_string(),
        },
        continued_reason: r.continued_reason.clone().unwrap_or_default(),
        step_period_s: p.step_period.first().copied().unwrap_or(0.0),
        ..Default::default()
    };
    for i in 0..n {
        let x = p.x.get(i).unwrap_or(&x0);
        msg.x.extend(x.iter());
        msg.u.extend(p.u[i].iter());
        match p.k_fb.get(i) {
            // row-major nu × nx
            Some(k) if p.x.len() > i => {
                for a in 0..nu {
                    for b in 0..nx {
                        msg.k.push(k[(a, b)]);
                    }
                }
            }
            _ => msg.k.extend(std::iter::repeat_n(0.0, nu * nx)),
        }
        msg.footholds.push(x[0] + x[1]);
        let mut q = footfall_model::FullState::<f64>::zeros(walker.chain().dof());
        msg.energy
            .push(match walker.unproject(x.as_slice(), &mut q) {
                Ok(()) => walker.energy(&q),
                Err(_) => 0.0,
            });
        // a touchdown without a curve of capture goes out as one placed nobody knows how
        match r.capture_energy_j.get(i).copied().filter(|e| e.is_finite()) {
            Some(e) => {
                msg.capture_energy.push(e);
                msg.placement
                    .push(placement_code(r.placement.get(i).copied()));
            }
            None => {
                msg.capture_energy.push(0.0);
                msg.placement.push(PlanMsg::PLACED_UNKNOWN);
            }
        }
    }
    msg
}

/// The `plan` message's code of a touchdown's placement ([`PlanMsg::placement`]).
pub fn placement_code(p: Option<Placement>) -> u8 {
    match p {
        None | Some(Placement::Unknown) => PlanMsg::PLACED_UNKNOWN,
        Some(Placement::Gait) => PlanMsg::PLACED_GAIT,
        Some(Placement::EnergyMethod(SeedPhase::Accumulate)) => PlanMsg::PLACED_ACCUMULATE,
        Some(Placement::EnergyMethod(SeedPhase::Keep)) => PlanMsg::PLACED_KEEP,
        Some(Placement::EnergyMethod(SeedPhase::Shed)) => PlanMsg::PLACED_SHED,
        // the prefix's own steps are never a placement: not known
        Some(Placement::EnergyMethod(SeedPhase::Prefix)) => PlanMsg::PLACED_UNKNOWN,
    }
}
