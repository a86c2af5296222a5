//! The planner node: once per step, from the latest impact and terrain map, plan the next N
//! steps (footholds, motion, gains) and publish `plan` and `planner/status`.
//!
//! ```text
//! footfall-planner --config planner.json5
//! ```

use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use clap::Parser;
use footfall_model::gait::starting_gait;
use footfall_model::poincare::{JacobianMethod, Settings};
use footfall_model::ModelKind;
use footfall_msgs::config::{self, NetConfig};
use footfall_msgs::net::Node;
use footfall_msgs::{Impact, PlanMsg, PlannerStatus, TerrainCost, TerrainMap, Topic};
use footfall_planner::cycle::{perceived, plan_msg, MapHistory};
use footfall_planner::mpc::{Mpc, MpcSettings};
use serde::{Deserialize, Serialize};

/// The planner node of footfall: SLQ over Poincaré maps, once per step, over the terrain
/// perception has mapped so far.
///
/// It subscribes to `robot/impact`, `terrain/map` and `terrain/cost` and publishes `plan` and
/// `planner/status` under `footfall/<robot>/`. Settings come from a JSON5 file (all optional);
/// flags override it.
#[derive(Parser, Debug)]
#[command(name = "footfall-planner", version)]
struct Args {
    /// JSON5 configuration file (see deploy/config/planner.json5).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Model to plan for: cgw or five-link.
    #[arg(long)]
    model: Option<String>,
    /// lockstep (wait for the map a touchdown needs; no deadline) or realtime.
    #[arg(long)]
    clock: Option<String>,
    /// Zenoh endpoint to listen on, e.g. tcp/127.0.0.1:7448.
    #[arg(long)]
    listen: Vec<String>,
    /// Zenoh endpoints to connect to.
    #[arg(long)]
    connect: Vec<String>,
    /// Robot name (keys are footfall/<robot>/...).
    #[arg(long)]
    robot: Option<String>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct PlannerConfig {
    model: String,
    /// Slope of the nominal gait, rad.
    slope: f64,
    /// Horizon N, steps.
    steps: usize,
    max_iterations: usize,
    /// Gaps are planned this much wider on each side, m.
    gap_margin_m: f64,
    /// Realtime: the solve's deadline as a fraction of the nominal step period.
    deadline_fraction: f64,
    clock: String,
    /// Lockstep: how long to wait for the map a touchdown needs, s.
    map_wait_s: f64,
    net: NetConfig,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig {
            model: "cgw".into(),
            slope: 0.0,
            steps: 5,
            max_iterations: 20,
            gap_margin_m: 0.05,
            deadline_fraction: 0.5,
            clock: "lockstep".into(),
            map_wait_s: 10.0,
            net: NetConfig::default(),
        }
    }
}

fn main() -> anyhow::Result<()> {
    footfall_msgs::process::init_logging();
    let args = Args::parse();
    let mut cfg: PlannerConfig = match &args.config {
        Some(p) => config::load(p)?,
        None => PlannerConfig::default(),
    };
    if let Some(m) = args.model {
        cfg.model = m;
    }
    if let Some(c) = args.clock {
        cfg.clock = c;
    }
    if let Some(r) = args.robot {
        cfg.net.robot = r;
    }
    cfg.net.override_endpoints(args.listen, args.connect);
    let lockstep = match cfg.clock.as_str() {
        "lockstep" => true,
        "realtime" => false,
        other => bail!("clock `{other}`: expected lockstep or realtime"),
    };
    let kind: ModelKind = cfg.model.parse().map_err(|e: String| anyhow::anyhow!(e))?;
    if kind == ModelKind::Nip {
        bail!("the planner node plans for cgw or five-link");
    }
    let stop = footfall_msgs::process::stop_on_signal().context("installing the Ctrl-C handler")?;
    let (walker, gait) = starting_gait(kind, cfg.slope, &Settings::default())
        .map_err(|e| anyhow::anyhow!("no nominal gait: {e}"))?;
    let period = gait.period_s;
    let bounds = footfall_planner::walk::WalkSettings::for_model(kind, 1, 0.0).bounds;
    let mut mpc = Mpc::new(
        walker,
        gait,
        MpcSettings {
            steps: cfg.steps,
            method: JacobianMethod::Analytic,
            max_iterations: cfg.max_iterations,
            gap_margin_m: cfg.gap_margin_m,
        },
    );
    let mut node = Node::open("planner", &cfg.net)?;
    let sub_impact = node.subscriber::<Impact>(Topic::Impact)?;
    let sub_map = node.subscriber::<TerrainMap>(Topic::Map)?;
    let sub_cost = node.subscriber::<TerrainCost>(Topic::Cost)?;
    let mut pub_plan = node.publisher::<PlanMsg>(Topic::Plan)?;
    let mut pub_status = node.publisher::<PlannerStatus>(Topic::PlannerStatus)?;
    node.declare_ready()?;
    let mut maps = MapHistory::default();
    tracing::info!(
        model = kind.name(),
        lockstep,
        steps = cfg.steps,
        "planner up"
    );
    while !stop.load(Ordering::Relaxed) {
        let Some(first) = sub_impact.recv_timeout(Duration::from_millis(100)) else {
            maps.pull(sub_map.drain(), sub_cost.drain());
            continue;
        };
        // the newest impact only: an older one is already history
        let impact = sub_impact.latest().unwrap_or(first);
        if impact.model != kind.name() {
            tracing::warn!(model = %impact.model, "impact from another model ignored");
            continue;
        }
        maps.pull(sub_map.drain(), sub_cost.drain());
        let mut warnings = Vec::new();
        // lockstep: the map made from exactly the scans published before this touchdown, so the
        // plan does not depend on how far perception has got since
        let (map, cost) = if lockstep {
            let want = impact.last_scan_seq;
            let end = Instant::now() + Duration::from_secs_f64(cfg.map_wait_s);
            while maps.exact(want).is_none() && Instant::now() < end {
                std::thread::sleep(Duration::from_millis(2));
                maps.pull(sub_map.drain(), sub_cost.drain());
            }
            match maps.exact(want) {
                Some((m, c)) => (Some(m.clone()), Some(c.clone())),
                None => {
                    warnings.push(format!(
                        "no map of scan {want} after {:.1} s; planning on the newest",
                        cfg.map_wait_s
                    ));
                    (maps.map.back().cloned(), maps.cost.back().cloned())
                }
            }
        } else {
            (maps.map.back().cloned(), maps.cost.back().cloned())
        };
        let (terrain, cloud) = perceived(&map, &cost, cfg.slope, &mut warnings);
        let started = Instant::now();
        let deadline =
            (!lockstep).then(|| started + Duration::from_secs_f64(cfg.deadline_fraction * period));
        let result = mpc.replan(impact.step, &impact.x, &impact.u, terrain, &cloud, deadline);
        let solve = started.elapsed().as_secs_f64();
        let deadline_s = cfg.deadline_fraction * period;
        let mut status = PlannerStatus {
            step: impact.step,
            solve_time_s: solve,
            deadline_s: if lockstep { 0.0 } else { deadline_s },
            deadline_missed: !lockstep && solve > deadline_s,
            ..Default::default()
        };
        match result {
            Ok(r) => {
                warnings.extend(r.warnings.iter().cloned());
                let mut msg = plan_msg(&r, mpc.walker(), impact.step, &bounds, solve);
                status.iterations = msg.iterations;
                status.cost = msg.cost;
                status.status = msg.status.clone();
                pub_plan.publish(&mut msg, impact.header.stamp_ns)?;
                tracing::info!(
                    step = impact.step,
                    first = r.first_step,
                    iterations = msg.iterations,
                    solve_ms = solve * 1e3,
                    status = %msg.status,
                    "plan"
                );
            }
            Err(e) => {
                status.status = "failed".into();
                warnings.push(format!("no plan: {e}"));
                tracing::warn!(step = impact.step, reason = %e, "planning failed");
            }
        }
        for w in &warnings {
            tracing::warn!(step = impact.step, "{w}");
        }
        status.warnings = warnings;
        pub_status.publish(&mut status, impact.header.stamp_ns)?;
    }
    tracing::info!(
        impacts = sub_impact.received(),
        invalid_impacts = sub_impact.invalid(),
        invalid_maps = sub_map.invalid(),
        invalid_costs = sub_cost.invalid(),
        "planner stopping"
    );
    node.close()?;
    Ok(())
}
