//! The stack chooses its ports before its nodes bind them, so another process can take one in
//! between (two campaigns started at once). `launch::stack` then starts again on new ports.
//! Real zenoh sessions on 127.0.0.1 (multicast off); the nodes run in-process in `footfall node`.

use std::net::TcpListener;
use std::path::PathBuf;

use footfall_launch::stack::{run_with, NodeCommand, Ports, SimRequest};

fn node(name: &str) -> anyhow::Result<NodeCommand> {
    Ok(NodeCommand {
        exe: PathBuf::from(env!("CARGO_BIN_EXE_footfall")),
        args: vec!["node".into(), name.into()],
    })
}

fn request(name: &str) -> SimRequest {
    let run_dir =
        std::env::temp_dir().join(format!("footfall-ports-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&run_dir);
    SimRequest {
        model: "cgw".into(),
        terrain: concat!(env!("CARGO_MANIFEST_DIR"), "/terrains/flat.toml").into(),
        steps: 3,
        realtime: false,
        seed: 1,
        horizon: 3,
        run_dir,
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
    }
}

#[test]
fn a_port_taken_before_its_node_binds_it_makes_the_stack_start_again_on_new_ports() {
    // each node's port taken in turn on the first attempt, by a listener of this process
    for taken in ["sim", "planner", "monitor"] {
        let holder = TcpListener::bind("127.0.0.1:0").unwrap();
        let held = holder.local_addr().unwrap().port();
        let mut attempts = Vec::new();
        let req = request(taken);
        let report = run_with(
            &req,
            &node,
            &mut || {
                let mut p = Ports::free()?;
                if attempts.is_empty() {
                    match taken {
                        "sim" => p.sim = held,
                        "planner" => p.planner = held,
                        _ => p.monitor = held,
                    }
                }
                attempts.push(p);
                Ok(p)
            },
            &mut |_| {},
        )
        .unwrap_or_else(|e| panic!("{taken}: {e:#}"));
        assert_eq!(attempts.len(), 2, "{taken}: {attempts:?}");
        assert_eq!(report.steps, 3, "{taken}: {report:?}");
        assert_eq!(report.falls, 0, "{taken}: {report:?}");
        drop(holder);
    }
}

#[test]
fn two_stacks_started_at_once_both_walk() {
    let walks: Vec<_> = ["twin-a", "twin-b"]
        .into_iter()
        .map(|name| {
            std::thread::spawn(move || {
                let req = request(name);
                run_with(&req, &node, &mut Ports::free, &mut |_| {})
            })
        })
        .collect();
    for w in walks {
        let r = w.join().unwrap().unwrap();
        assert_eq!(r.steps, 3, "{r:?}");
        assert_eq!(r.falls, 0, "{r:?}");
    }
}
