//! Parallel linearization: given a rollout's states and controls, the N steps' A_n, B_n are
//! independent of one another, so they are computed on [`SlqOptions::threads`] threads at once,
//! the caller's and `threads - 1` scoped helpers, each stepping its own copy of the model
//! ([`StepModel::fork`], made once per solve).
//!
//! This is the planner's one exception to "algorithm crates spawn no threads": the helpers are
//! scoped (they end before [`Counting::linearize`] returns, nothing outlives a solve), and the
//! result does not depend on them: each step's A, B is a function of its (x_n, u_n) alone,
//! computed by a model that steps bit for bit like the caller's, and put at index n whichever
//! thread computed it, so the plan is bit-identical to the serial one (`threads: 1`, or a model
//! without [`StepModel::fork`]). The steps are handed out one at a time from a shared counter,
//! which balances the threads when some steps integrate longer than others.
//!
//! [`SlqOptions::threads`]: super::SlqOptions::threads

use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::{DMatrix, DVector};

use crate::problem::{StepEval, StepModel};
use crate::PlanError;

/// The model as the solver sees it: counts the steps it linearizes, for the iteration log, and
/// holds the copies of the model that linearize on the helper threads.
pub(super) struct Counting<'a, M> {
    pub(super) model: &'a mut M,
    pub(super) linearized: usize,
    /// One copy of the model and its evaluation buffers per helper thread (none: serial).
    forks: Vec<(Box<dyn StepModel + Send>, StepEval)>,
}

impl<'a, M: StepModel> Counting<'a, M> {
    /// `threads` linearizing threads in all (at most one per step of the `horizon`), as many as
    /// the model can be forked for.
    pub(super) fn new(model: &'a mut M, threads: usize, horizon: usize) -> Self {
        let helpers = threads.min(horizon).saturating_sub(1);
        let (nx, nu) = (model.nx(), model.nu());
        let forks = (0..helpers)
            .map_while(|_| model.fork().map(|f| (f, StepEval::new(nx, nu))))
            .collect();
        Counting {
            model,
            linearized: 0,
            forks,
        }
    }

    /// Whether A, B are computed on more than one thread.
    pub(super) fn parallel(&self) -> bool {
        !self.forks.is_empty()
    }

    /// A_n, B_n of P at (xs[n], us[n]) for every step n, into `a`, `b` (cleared first). On a
    /// failed step, the error of the first step that fails, as the serial loop returns it.
    pub(super) fn linearize(
        &mut self,
        xs: &[DVector<f64>],
        us: &[DVector<f64>],
        eval: &mut StepEval,
        a: &mut Vec<DMatrix<f64>>,
        b: &mut Vec<DMatrix<f64>>,
    ) -> Result<(), PlanError> {
        a.clear();
        b.clear();
        let n = us.len();
        if !self.parallel() {
            for i in 0..n {
                self.linearized += 1;
                self.model.step(&xs[i], &us[i], true, eval)?;
                a.push(eval.a.clone());
                b.push(eval.b.clone());
            }
            return Ok(());
        }
        let next = AtomicUsize::new(0);
        let (next, model) = (&next, &mut *self.model);
        let mut done = std::thread::scope(|s| {
            let helpers: Vec<_> = self
                .forks
                .iter_mut()
                .map(|(fork, ev)| s.spawn(move || work(fork.as_mut(), ev, xs, us, next)))
                .collect();
            let mut done = work(model, eval, xs, us, next);
            for h in helpers {
                match h.join() {
                    Ok(d) => done.extend(d),
                    // a helper's panic is the caller's, as it would be on one thread
                    Err(p) => std::panic::resume_unwind(p),
                }
            }
            done
        });
        self.linearized += done.len();
        done.sort_by_key(|(i, _)| *i);
        for (_, r) in done {
            let (ai, bi) = r?;
            a.push(ai);
            b.push(bi);
        }
        if a.len() != n {
            // unreachable: every index below n is handed out and computed unless a step failed
            return Err(PlanError::Input(format!(
                "parallel linearization computed {} of {n} steps",
                a.len()
            )));
        }
        Ok(())
    }
}

/// The (n, A_n, B_n) of one thread: steps taken from `next` until none is left or one fails
/// (its error is returned at its index; every lower index has been handed out by then, so the
/// first failing step is always among the results).
type Linearized = Vec<(usize, Result<(DMatrix<f64>, DMatrix<f64>), PlanError>)>;

fn work<S: StepModel + ?Sized>(
    model: &mut S,
    eval: &mut StepEval,
    xs: &[DVector<f64>],
    us: &[DVector<f64>],
    next: &AtomicUsize,
) -> Linearized {
    let mut done = Vec::new();
    loop {
        let i = next.fetch_add(1, Ordering::Relaxed);
        if i >= us.len() {
            return done;
        }
        let r = model
            .step(&xs[i], &us[i], true, eval)
            .map(|()| (eval.a.clone(), eval.b.clone()));
        let failed = r.is_err();
        done.push((i, r));
        if failed {
            return done;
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
        self.model.step(x, u, jacobians, out)
    }
    fn energy(&self, x: &DVector<f64>) -> f64 {
        self.model.energy(x)
    }
}
