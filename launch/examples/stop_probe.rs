//! Replan every touchdown of recorded walks with the current planner and say, per touchdown,
//! whether it made a fresh plan or why not (issue 11's stop analysis).
//!
//! `cargo run --release --example stop_probe -- DIR/cgw-6/walk.mcap ...`

use anyhow::{Context, Result};
use footfall_msgs::{decode, Impact, NodeConfig, TerrainCost, TerrainMap, Topic};
use footfall_planner_node::{MapHistory, PlannerConfig, PlannerNode};

fn main() -> Result<()> {
    let mut fresh_total = 0;
    let mut total = 0;
    for file in std::env::args().skip(1) {
        let rec = footfall_recorder::read_recording(std::path::Path::new(&file))
            .with_context(|| format!("reading {file}"))?;
        let (mut impacts, mut maps, mut costs) = (Vec::<Impact>::new(), Vec::new(), Vec::new());
        let mut cfg: Option<PlannerConfig> = None;
        for m in &rec.messages {
            match Topic::from_key(&m.topic) {
                Some(Topic::Impact) => impacts.extend(decode::<Impact>(&m.data).ok()),
                Some(Topic::Map) => maps.extend(decode::<TerrainMap>(&m.data).ok()),
                Some(Topic::Cost) => costs.extend(decode::<TerrainCost>(&m.data).ok()),
                Some(Topic::Config) => {
                    if let Ok(c) = decode::<NodeConfig>(&m.data) {
                        if c.node == "planner" {
                            cfg = serde_json::from_str(&c.json).ok();
                        }
                    }
                }
                _ => {}
            }
        }
        let mut cfg = cfg.context("no planner config")?;
        cfg.clock = footfall_msgs::Clock::Lockstep;
        let mut planner = PlannerNode::new(cfg)?;
        let history = MapHistory {
            map: maps.into(),
            cost: costs.into(),
        };
        println!("== {file}");
        for imp in &impacts {
            let (map, cost) = history.exact(imp.last_scan_seq).unzip();
            let c = planner.on_impact(imp, map, cost, Vec::new());
            let why = &c.status.continued_reason;
            total += 1;
            if why.is_empty() {
                fresh_total += 1;
            }
            let short: String = why.chars().take(1200).collect();
            if std::env::var_os("EXACT").is_some() {
                println!("  exact impact {}: x {:?} u {:?}", imp.step, imp.x, imp.u);
                if let Some(p) = &c.plan {
                    println!(
                        "    plan first {} u {:?} footholds {:?}",
                        p.first_step, p.u, p.footholds
                    );
                }
            }
            println!(
                "  impact {:>2} src {} x {:?} u {:?}: {}",
                imp.step,
                imp.source,
                imp.x
                    .iter()
                    .map(|v| (v * 1e4).round() / 1e4)
                    .collect::<Vec<_>>(),
                imp.u
                    .iter()
                    .map(|v| (v * 1e3).round() / 1e3)
                    .collect::<Vec<_>>(),
                if why.is_empty() {
                    "fresh".to_string()
                } else {
                    short
                }
            );
        }
    }
    println!("fresh plans at {fresh_total} of {total} recorded touchdowns");
    Ok(())
}
