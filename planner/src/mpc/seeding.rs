//! The energy-method seed of a replan (thesis 6.2, Fig 6.6), in time.
//!
//! Lockstep seeds inline, however long the search takes. In real time the search runs on a
//! thread of its own and the replan waits for it at most [`SEED_INLINE_SHARE`] of its deadline:
//! a search still running then goes on in the background, and the replan keeps the previous
//! plan as far as its steps walk without a solve (the robot does that with a late plan too, and
//! the search gets the cores). The next replan waits for it a while longer, and the first
//! replan after it ends takes the found seed's steps as its prefix, as lockstep's next replan
//! would have (its own search then only extends them). No second search starts while one runs.
//! A search that ends within the wait gives exactly lockstep's seed: the same search on the same
//! inputs.

use std::sync::mpsc::{self, Receiver, RecvTimeoutError, TryRecvError};
use std::time::{Duration, Instant};

use footfall_model::poincare::{step, Settings, StepData};
use footfall_model::AnyWalker;
use nalgebra::DVector;

use super::Placement;
use crate::seed::{seed_horizon, SeedError, SeedPhase, SeedSettings};

/// In real time, the share of the time to the deadline a replan waits for its seed search
/// before it goes on without it (the rest is SLQ's).
pub const SEED_INLINE_SHARE: f64 = 0.4;

/// What seeding a horizon gave.
#[derive(Debug, Clone)]
pub(super) struct SeedOutcome {
    /// One control per step of the horizon.
    pub controls: Vec<DVector<f64>>,
    /// How many leading controls are the prefix given, unchanged.
    pub stitched: usize,
    /// How many of the prefix's steps walk on the terrain searched over.
    pub prefix_walks: usize,
    /// Evaluations of P the search spent (0 without a search).
    pub rollouts: usize,
    /// The last budget the search ran under.
    pub budget: usize,
    /// The energy method found the controls (not the gait's fallback).
    pub found: bool,
    /// How each control's touchdown was placed: the new steps by the energy method (with its
    /// phase) or the gait; [`Placement::Unknown`] for the prefix's (the replan knows them).
    pub placed: Vec<Placement>,
    pub warnings: Vec<String>,
}

/// The evaluation budget of a search with the time left to a deadline (`budget_seeder`).
pub(super) type Rebudget = Option<(Instant, Duration, usize)>;

/// The seed of the horizon from `x1`: `prefix` then the energy method's steps; when the prefix
/// does not walk, a search from scratch; when nothing is found, the gait's controls for every
/// step. Deterministic.
pub(super) fn seed_now(
    walker: &AnyWalker,
    x1: &[f64],
    prefix: &[Vec<f64>],
    n_steps: usize,
    ss: &mut SeedSettings,
    nominal: &DVector<f64>,
    rebudget: Rebudget,
) -> SeedOutcome {
    let mut out = SeedOutcome {
        controls: Vec::new(),
        stitched: 0,
        prefix_walks: prefix.len(),
        rollouts: 0,
        budget: ss.max_rollouts,
        found: true,
        placed: Vec::new(),
        warnings: Vec::new(),
    };
    let result = match seed_horizon(walker, x1, prefix, n_steps, ss) {
        Ok(s) => Ok((s, prefix.len())),
        Err(e) => {
            if let SeedError::PrefixFalls { step, .. } = &e {
                out.prefix_walks = *step;
            }
            if prefix.is_empty() {
                Err(e)
            } else {
                out.warnings.push(format!(
                    "the previous plan does not walk on the terrain seen now ({e}); reseeded"
                ));
                if let Some((d, one_step, full)) = rebudget {
                    ss.max_rollouts = super::seed_budget(d, one_step, full);
                    out.budget = ss.max_rollouts;
                }
                seed_horizon(walker, x1, &[], n_steps, ss).map(|s| (s, 0))
            }
        }
    };
    match result {
        Ok((s, stitched)) => {
            out.rollouts = s.rollouts;
            out.controls = s.controls();
            out.stitched = stitched;
            out.placed = s
                .phase
                .iter()
                .map(|p| match p {
                    SeedPhase::Prefix => Placement::Unknown,
                    p => Placement::EnergyMethod(*p),
                })
                .collect();
        }
        Err(e) => {
            out.warnings
                .push(format!("no energy-method seed ({e}); seeded with the gait"));
            out.controls = vec![nominal.clone(); n_steps];
            out.placed = vec![Placement::Gait; n_steps];
            out.found = false;
        }
    }
    out
}

/// The seed of a replan that does not wait for a search: the prefix's steps that walk from
/// `x1`, and no more (a horizon that much shorter, if it is solved at all; the new steps join
/// when a search has found them); none walking: the gait's controls for the whole horizon.
pub(super) fn seed_without_search(
    walker: &AnyWalker,
    data: &mut StepData,
    x1: &[f64],
    prefix: &[Vec<f64>],
    n_steps: usize,
    nominal: &DVector<f64>,
    why: String,
) -> SeedOutcome {
    let walks = walking_prefix(walker, data, x1, &prefix[..prefix.len().min(n_steps)]);
    let placed = if walks == 0 {
        vec![Placement::Gait; n_steps]
    } else {
        vec![Placement::Unknown; walks]
    };
    let controls: Vec<DVector<f64>> = if walks == 0 {
        vec![nominal.clone(); n_steps]
    } else {
        prefix[..walks]
            .iter()
            .map(|u| DVector::from_column_slice(u))
            .collect()
    };
    SeedOutcome {
        controls,
        stitched: walks,
        prefix_walks: walks,
        rollouts: 0,
        budget: 0,
        found: false,
        placed,
        warnings: vec![why],
    }
}

/// How many of `controls` walk for `walker` one after the other from `x1`.
pub(super) fn walking_prefix<U: AsRef<[f64]>>(
    walker: &AnyWalker,
    data: &mut StepData,
    x1: &[f64],
    controls: &[U],
) -> usize {
    let mut x = x1.to_vec();
    for (k, u) in controls.iter().enumerate() {
        if step(walker, data, &x, u.as_ref(), None, &Settings::default()).is_err() {
            return k;
        }
        x.copy_from_slice(&data.x_next);
    }
    controls.len()
}

/// A seed search running in the background for the horizon from touchdown `first`.
pub(super) struct Pending {
    pub first: u64,
    pub started: Instant,
    /// The length of the prefix the search was given.
    pub prefix_len: usize,
    rx: Receiver<SeedOutcome>,
    done: Option<Box<SeedOutcome>>,
}

/// What became of a background search when a replan looked.
pub(super) enum Looked {
    Running(Pending),
    Done(u64, SeedOutcome),
    /// The search's thread ended without an outcome.
    Lost(u64),
}

impl Pending {
    pub fn look(mut self) -> Looked {
        if let Some(out) = self.done.take() {
            return Looked::Done(self.first, *out);
        }
        match self.rx.try_recv() {
            Ok(out) => Looked::Done(self.first, out),
            Err(TryRecvError::Empty) => Looked::Running(self),
            Err(TryRecvError::Disconnected) => Looked::Lost(self.first),
        }
    }

    /// Wait at most `timeout` for the search to end; whether it has.
    pub fn wait(&mut self, timeout: Duration) -> bool {
        if self.done.is_none() {
            match self.rx.recv_timeout(timeout) {
                Ok(out) => self.done = Some(Box::new(out)),
                Err(RecvTimeoutError::Timeout) => return false,
                Err(RecvTimeoutError::Disconnected) => {}
            }
        }
        true
    }
}

/// Start [`seed_now`] on a thread of its own and wait for it until `until`: its outcome, or the
/// search left running.
#[allow(clippy::too_many_arguments)]
pub(super) fn seed_until(
    walker: AnyWalker,
    x1: Vec<f64>,
    prefix: Vec<Vec<f64>>,
    n_steps: usize,
    mut ss: SeedSettings,
    nominal: DVector<f64>,
    rebudget: Rebudget,
    first: u64,
    until: Instant,
) -> Result<SeedOutcome, Option<Pending>> {
    let (tx, rx) = mpsc::channel();
    let started = Instant::now();
    let prefix_len = prefix.len();
    let spawned = std::thread::Builder::new()
        .name("seed-search".into())
        .spawn(move || {
            let out = seed_now(&walker, &x1, &prefix, n_steps, &mut ss, &nominal, rebudget);
            // the planner may have gone: nobody to tell
            let _ = tx.send(out);
        });
    if spawned.is_err() {
        return Err(None);
    }
    match rx.recv_timeout(until.saturating_duration_since(Instant::now())) {
        Ok(out) => Ok(out),
        Err(RecvTimeoutError::Timeout) => Err(Some(Pending {
            first,
            started,
            prefix_len,
            rx,
            done: None,
        })),
        Err(RecvTimeoutError::Disconnected) => Err(None),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use footfall_model::gait::starting_gait;
    use footfall_model::{ModelKind, Terrain};

    #[test]
    fn a_search_left_running_gives_the_seed_an_inline_search_gives() {
        let (w, gait) =
            starting_gait(ModelKind::FiveLink, 0.0, &Settings::default()).expect("a gait");
        let box_ahead = Terrain::new(
            "a box ahead",
            vec![
                [-2.0, 0.0],
                [1.4, 0.0],
                [1.4, 0.04],
                [1.8, 0.04],
                [1.8, 0.0],
                [20.0, 0.0],
            ],
            vec![],
            0.0,
        )
        .expect("terrain");
        let w = w.with_planning_margins(true).on(box_ahead);
        let ss = SeedSettings::for_gait(&w, &gait);
        let nominal = DVector::from_column_slice(&gait.u);
        let inline = seed_now(&w, &gait.x, &[], 5, &mut ss.clone(), &nominal, None);
        assert!(inline.found, "{:?}", inline.warnings);
        // no wait at all: the search is left running, then taken when it ends
        let started = Instant::now();
        let mut pending = match seed_until(
            w.clone(),
            gait.x.clone(),
            Vec::new(),
            5,
            ss,
            nominal,
            None,
            7,
            started,
        ) {
            Err(Some(p)) => p,
            Ok(_) => panic!(
                "a search of {} rollouts ended before it started",
                inline.rollouts
            ),
            Err(None) => panic!("no search thread"),
        };
        assert_eq!(pending.first, 7);
        assert!(
            pending.wait(Duration::from_secs(60)),
            "the search did not end"
        );
        let Looked::Done(first, out) = pending.look() else {
            panic!("no outcome");
        };
        assert_eq!(first, 7);
        assert_eq!(out.controls, inline.controls);
        assert_eq!(
            (out.rollouts, out.stitched, out.found),
            (inline.rollouts, 0, true)
        );
    }
}
