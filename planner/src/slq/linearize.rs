//! Parallel linearization: given a rollout's states and controls, the N steps' A_n, B_n are
//! independent of one another, so they are computed on [`SlqOptions::threads`] threads at once,
//! the caller's and `threads - 1` helpers, each stepping its own copy of the model
//! ([`StepModel::fork`]). The helpers are started once per solve and take one job per
//! linearization from a channel.
//!
//! This is the planner's one exception to "algorithm crates spawn no threads": the helpers end
//! with the solve that started them (when it drops their channel; they are not joined, so a
//! solve never waits for a helper the scheduler has not run yet: the caller's thread takes every
//! step no helper has taken, and a step a helper has taken but not delivered within about one
//! step's time it computes too, first result wins), and the
//! result does not depend on them: each step's A, B is a function of its (x_n, u_n) alone,
//! computed by a model that steps bit for bit like the caller's, and put at index n whichever
//! thread computed it, so the plan is bit-identical to the serial one (`threads: 1`, or a model
//! without [`StepModel::fork`]). The steps are handed out one at a time from a shared counter,
//! which balances the threads when some steps integrate longer than others.
//!
//! [`SlqOptions::threads`]: super::SlqOptions::threads

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError, Sender};
use std::sync::Arc;
use std::time::{Duration, Instant};

use nalgebra::{DMatrix, DVector};

use crate::problem::{StepEval, StepModel};
use crate::PlanError;

/// A step's A, B, or why it failed, at its index.
type Linearized = (usize, Result<(DMatrix<f64>, DMatrix<f64>), PlanError>);

/// One linearization, as a helper sees it: the states and controls, the counter the steps are
/// handed out from, and where the results go.
struct Job {
    xs: Arc<[DVector<f64>]>,
    us: Arc<[DVector<f64>]>,
    next: Arc<AtomicUsize>,
    done: Sender<Linearized>,
}

/// The model as the solver sees it: counts the steps it linearizes, for the iteration log, and
/// holds the helper threads that linearize with it.
pub(super) struct Counting<'a, M> {
    pub(super) model: &'a mut M,
    pub(super) linearized: usize,
    /// The solve's time budget, once armed ([`Counting::arm`]), and how long steps take.
    clock: Clock,
    /// Where each helper takes its jobs from (none: serial). A helper owns its copy of the model
    /// and ends when its sender is dropped with the solve; it is not joined, so that a solve
    /// never waits for a helper the scheduler has not run yet.
    helpers: Vec<Sender<Job>>,
}

impl<'a, M: StepModel> Counting<'a, M> {
    /// `threads` linearizing threads in all (at most one per step of the `horizon`), as many as
    /// the model can be forked for.
    pub(super) fn new(model: &'a mut M, threads: usize, horizon: usize) -> Self {
        let wanted = threads.min(horizon).saturating_sub(1);
        let (nx, nu) = (model.nx(), model.nu());
        let mut helpers = Vec::with_capacity(wanted);
        for _ in 0..wanted {
            let Some(mut fork) = model.fork() else { break };
            let (tx, rx) = channel::<Job>();
            let spawned = std::thread::Builder::new()
                .name("slq-linearize".into())
                .spawn(move || {
                    let mut eval = StepEval::new(nx, nu);
                    while let Ok(job) = rx.recv() {
                        work(fork.as_mut(), &mut eval, &job.xs, &job.us, &job.next, |r| {
                            // the solve stopped waiting (a lower step failed): nothing to do
                            let _ = job.done.send(r);
                        });
                    }
                });
            // no thread to be had: linearize with the ones there are
            if spawned.is_err() {
                break;
            }
            helpers.push(tx);
        }
        Counting {
            model,
            linearized: 0,
            clock: Clock {
                deadline: None,
                reserve: Duration::ZERO,
                plain: Duration::ZERO,
                linearized: Duration::ZERO,
            },
            helpers,
        }
    }

    /// From now on, refuse (with [`PlanError::Deadline`]) an evaluation of P that is not
    /// expected to end `reserve` before `deadline`: the time a step takes is the last one's of
    /// its kind (with or without Jacobians), measured here.
    pub(super) fn arm(&mut self, deadline: Instant, reserve: Duration) {
        self.clock.deadline = Some(deadline);
        self.clock.reserve = reserve;
    }

    /// Whether `steps` more evaluations of P (with Jacobians or not) would end past the
    /// deadline, less its reserve.
    pub(super) fn out_of_time(&self, steps: usize, jacobians: bool) -> bool {
        let c = &self.clock;
        c.deadline.is_some_and(|d| {
            let each = if jacobians {
                c.linearized.max(c.plain)
            } else {
                c.plain
            };
            Instant::now() + each * steps as u32 + c.reserve >= d
        })
    }

    /// One evaluation of P on the caller's thread, timed for [`Counting::out_of_time`].
    fn timed_step(
        &mut self,
        x: &DVector<f64>,
        u: &DVector<f64>,
        jacobians: bool,
        out: &mut StepEval,
    ) -> Result<(), PlanError> {
        if self.out_of_time(1, jacobians) {
            return Err(PlanError::Deadline);
        }
        let t = Instant::now();
        let r = self.model.step(x, u, jacobians, out);
        let took = t.elapsed();
        if jacobians {
            self.clock.linearized = took;
        } else {
            self.clock.plain = took;
        }
        r
    }

    /// Whether A, B are computed on more than one thread.
    pub(super) fn parallel(&self) -> bool {
        !self.helpers.is_empty()
    }

    /// A_n, B_n of P at (xs[n], us[n]) for every step n, into `a[n]`, `b[n]` (one per step;
    /// on the caller's thread alone this allocates nothing). On a failed step, the error of the
    /// first step that fails, as the serial loop returns it.
    pub(super) fn linearize(
        &mut self,
        xs: &[DVector<f64>],
        us: &[DVector<f64>],
        eval: &mut StepEval,
        a: &mut [DMatrix<f64>],
        b: &mut [DMatrix<f64>],
    ) -> Result<(), PlanError> {
        let n = us.len();
        if !self.parallel() {
            for i in 0..n {
                self.linearized += 1;
                self.timed_step(&xs[i], &us[i], true, eval)?;
                a[i].copy_from(&eval.a);
                b[i].copy_from(&eval.b);
            }
            return Ok(());
        }
        if self.out_of_time(n.div_ceil(self.helpers.len() + 1), true) {
            return Err(PlanError::Deadline);
        }
        let xs_all: Arc<[DVector<f64>]> = xs[..n].into();
        let us_all: Arc<[DVector<f64>]> = us.into();
        let next = Arc::new(AtomicUsize::new(0));
        let (tx, rx): (Sender<Linearized>, Receiver<Linearized>) = channel();
        self.helpers.retain(|h| {
            h.send(Job {
                xs: xs_all.clone(),
                us: us_all.clone(),
                next: next.clone(),
                done: tx.clone(),
            })
            .is_ok()
        });
        drop(tx);
        // this thread takes steps from the same counter
        let mut results = BTreeMap::new();
        let mut first_error = n;
        let record =
            |results: &mut BTreeMap<usize, _>, first_error: &mut usize, (i, r): Linearized| {
                if r.is_err() && i < *first_error {
                    *first_error = i;
                    next.fetch_max(n, Ordering::Relaxed);
                }
                results.entry(i).or_insert(r);
            };
        let started = Instant::now();
        let mut own = 0u32;
        work(&mut *self.model, eval, xs, us, &next, |r| {
            own += 1;
            record(&mut results, &mut first_error, r);
        });
        // What is left are the steps a helper has taken (every step below the first failure has
        // been handed out: the counter only grows). Wait for each about as long as a step takes
        // here, then take it on this thread too: the same inputs give the same A, B on any copy
        // of the model, so whichever comes first is the result, and a helper the scheduler has
        // put aside costs this thread at most one step's wait.
        let patience = started.elapsed() / own.max(1);
        while let Some(missing) = (0..first_error).find(|i| !results.contains_key(i)) {
            match rx.recv_timeout(patience) {
                Ok(r) => record(&mut results, &mut first_error, r),
                Err(RecvTimeoutError::Timeout | RecvTimeoutError::Disconnected) => {
                    let r = self
                        .model
                        .step(&xs[missing], &us[missing], true, eval)
                        .map(|()| (eval.a.clone(), eval.b.clone()));
                    record(&mut results, &mut first_error, (missing, r));
                }
            }
        }
        // the steps the serial loop would have linearized, whoever computed them
        self.linearized += (first_error + 1).min(n);
        for (i, r) in results.into_iter().take(first_error + 1) {
            let (ai, bi) = r?;
            a[i] = ai;
            b[i] = bi;
        }
        Ok(())
    }
}

/// A solve's deadline, the time kept in reserve before it (for what follows the last
/// evaluation of P: the gains' backward pass), and how long the last step of each kind took.
struct Clock {
    deadline: Option<Instant>,
    reserve: Duration,
    plain: Duration,
    linearized: Duration,
}

/// Take steps from `next` until none is left or one fails (a failure stops the counter for the
/// others too), handing each (n, A_n, B_n) to `out`.
fn work<S: StepModel + ?Sized>(
    model: &mut S,
    eval: &mut StepEval,
    xs: &[DVector<f64>],
    us: &[DVector<f64>],
    next: &AtomicUsize,
    mut out: impl FnMut(Linearized),
) {
    loop {
        let i = next.fetch_add(1, Ordering::Relaxed);
        if i >= us.len() {
            return;
        }
        let r = model
            .step(&xs[i], &us[i], true, eval)
            .map(|()| (eval.a.clone(), eval.b.clone()));
        let failed = r.is_err();
        out((i, r));
        if failed {
            next.fetch_max(us.len(), Ordering::Relaxed);
            return;
        }
    }
}

impl<M: StepModel> StepModel for Counting<'_, M> {
    fn nx(&self) -> usize {
        self.model.nx()
    }
    fn nu(&self) -> usize {
        self.model.nu()
    }
    fn step(
        &mut self,
        x: &DVector<f64>,
        u: &DVector<f64>,
        jacobians: bool,
        out: &mut StepEval,
    ) -> Result<(), PlanError> {
        self.linearized += usize::from(jacobians);
        self.timed_step(x, u, jacobians, out)
    }
    fn energy(&self, x: &DVector<f64>) -> f64 {
        self.model.energy(x)
    }
}
