//! `footfall bench stack`: the networked stack's numbers.
//!
//! - plan delivery latency, planner → robot: a plan-sized `plan` message from one zenoh session
//!   to another over TCP on 127.0.0.1, one way, timed with one monotonic clock (both sessions
//!   live in this process, the bytes cross a real loopback link);
//! - the simulated robot's real-time factor: physics, sensors and the controller at 1 kHz,
//!   without the network, for the CGW and the 5-link;
//! - replan time as a fraction of the step period, from a lockstep walk of the whole stack.

use std::convert::Infallible;
use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::{bail, Result};
use footfall_controller::ControllerConfig;
use footfall_model::gait::starting_gait;
use footfall_model::poincare::Settings;
use footfall_model::terrain::Terrain;
use footfall_model::ModelKind;
use footfall_msgs::config::NetConfig;
use footfall_msgs::net::{free_port, Node};
use footfall_msgs::{PlanMsg, Topic};
use footfall_sim::{Advance, SensorNoise, SimRobot, World};
use serde::Serialize;

#[derive(Debug, Clone, Serialize)]
pub struct Latency {
    pub messages: usize,
    pub bytes: usize,
    pub p50_s: f64,
    pub p99_s: f64,
    pub max_s: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct RealTime {
    pub model: &'static str,
    pub rate_hz: f64,
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    pub real_time_factor: f64,
    pub steps: u64,
    pub tick_us: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct StackBench {
    pub plan_latency: Latency,
    pub real_time: Vec<RealTime>,
    pub replan_fraction_p50: Option<f64>,
    pub replan_fraction_p99: Option<f64>,
    pub replan_note: String,
}

fn pct(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    v[(((v.len() - 1) as f64) * p).round() as usize]
}

/// One-way delivery of plan-sized messages over loopback TCP.
pub fn plan_latency(messages: usize) -> Result<Latency> {
    let (pa, pb) = (free_port()?, free_port()?);
    let planner = Node::open("planner", &NetConfig::loopback("bench", pa, &[]))?;
    let robot = Node::open("sim", &NetConfig::loopback("bench", pb, &[pa]))?;
    let mut w = robot.watch("planner")?;
    if !w.wait_alive(Duration::from_secs(10)) {
        bail!("the two zenoh sessions did not connect on 127.0.0.1");
    }
    let sub = robot.subscriber::<PlanMsg>(Topic::Plan)?;
    let mut publ = planner.publisher::<PlanMsg>(Topic::Plan)?;
    std::thread::sleep(Duration::from_millis(300));
    // a 5-step CGW plan
    let (n, nx, nu) = (5usize, 4usize, 6usize);
    let mut msg = PlanMsg {
        nx: nx as u32,
        nu: nu as u32,
        x: vec![0.1; n * nx],
        u: vec![1.0; n * nu],
        k: vec![0.01; n * nu * nx],
        u_min: vec![0.0; nu],
        u_max: vec![10.0; nu],
        footholds: vec![1.0; n],
        energy: vec![100.0; n],
        step_period_s: 0.7,
        status: "converged".into(),
        ..Default::default()
    };
    let bytes = footfall_msgs::encode(&msg).len();
    let clock = Instant::now();
    let mut lat = Vec::with_capacity(messages);
    for i in 0..messages + 20 {
        let sent = clock.elapsed();
        msg.solve_time_s = sent.as_secs_f64();
        publ.publish(&mut msg, i as u64)?;
        let Some(got) = sub.recv_timeout(Duration::from_secs(2)) else {
            bail!("plan {i} was not delivered within 2 s");
        };
        let dt = clock.elapsed().as_secs_f64() - got.solve_time_s;
        if i >= 20 {
            lat.push(dt);
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let max = lat.iter().copied().fold(0.0, f64::max);
    Ok(Latency {
        messages,
        bytes,
        p50_s: pct(&mut lat, 0.5),
        p99_s: pct(&mut lat, 0.99),
        max_s: max,
    })
}

/// Physics, sensors and the controller at `rate_hz`, without the network, for `sim_time_s`.
pub fn real_time(kind: ModelKind, rate_hz: f64, sim_time_s: f64) -> Result<RealTime> {
    let (walker, gait) = starting_gait(kind, 0.0, &Settings::default())?;
    let walker = walker.on(Terrain::flat());
    let world = World::new(walker, &gait.x, &gait.u)?;
    let mut robot = SimRobot::new(
        world,
        ControllerConfig::default(),
        &gait.u,
        SensorNoise::default(),
        1,
    );
    let dt = 1.0 / rate_hz;
    let start = Instant::now();
    let mut ticks = 0u64;
    while robot.world().time() < sim_time_s {
        ticks += 1;
        match robot.tick(dt, |_| Ok::<(), Infallible>(()))? {
            Advance::Ran => {}
            Advance::Touchdown { .. } => {
                robot.touchdown()?;
            }
            Advance::Stood { .. } => break,
            Advance::Fell(f) => bail!("the {} fell in the benchmark: {f}", kind.name()),
        }
    }
    let wall = start.elapsed().as_secs_f64();
    let world = robot.world();
    Ok(RealTime {
        model: kind.name(),
        rate_hz,
        sim_time_s: world.time(),
        wall_time_s: wall,
        real_time_factor: world.time() / wall,
        steps: world.step_index(),
        tick_us: wall / ticks.max(1) as f64 * 1e6,
    })
}

/// All three measurements; the replan fraction from a lockstep walk of the CGW on `walk` (a
/// terrain file; none skips the walk).
pub fn run(messages: usize, sim_seconds: f64, walk: Option<&Path>) -> Result<StackBench> {
    eprintln!("plan delivery latency over loopback ({messages} plans) ...");
    let plan_latency = plan_latency(messages)?;
    let mut real_time_runs = Vec::new();
    for kind in [ModelKind::Cgw, ModelKind::FiveLink] {
        eprintln!(
            "real-time factor: {} for {sim_seconds} s of sim time ...",
            kind.name()
        );
        real_time_runs.push(real_time(kind, 1000.0, sim_seconds)?);
    }
    let (mut p50, mut p99, mut note) = (None, None, "not run (--no-walk)".to_string());
    if let Some(terrain) = walk {
        eprintln!("replan time: a lockstep walk on {} ...", terrain.display());
        let req = crate::stack::SimRequest {
            model: "cgw".into(),
            terrain: terrain.to_owned(),
            steps: 40,
            realtime: false,
            seed: 1,
            horizon: 5,
            run_dir: std::env::temp_dir()
                .join(format!("footfall-bench-stack-{}", std::process::id())),
            pushes: Vec::new(),
            peer: None,
            kill_planner_at: None,
            restart_planner_at: None,
            pause_planner_at: None,
            resume_planner_at: None,
            secure: false,
            odometry_error: false,
            slam: false,
            record: None,
            view: None,
            five_link: Default::default(),
        };
        let r = crate::stack::run(&req, &mut |_| {})?;
        let (_, gait) = starting_gait(ModelKind::Cgw, 0.0, &Settings::default())?;
        p50 = Some(r.plan_time_p50_s / gait.period_s);
        p99 = Some(r.plan_time_p99_s / gait.period_s);
        note = format!(
            "CGW, {} plans over {} steps, horizon 5, step period {:.3} s",
            r.plans, r.steps, gait.period_s
        );
    }
    Ok(StackBench {
        plan_latency,
        real_time: real_time_runs,
        replan_fraction_p50: p50,
        replan_fraction_p99: p99,
        replan_note: note,
    })
}
