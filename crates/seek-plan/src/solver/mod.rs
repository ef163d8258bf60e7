//! Solvers of the MPC problem (11), behind one trait.
//!
//! | solver | result | cost |
//! |---|---|---|
//! | [`Exhaustive`] | the optimum (the reference: every move sequence, the paper's scenario tree) | `b^I` leaves, `b` = moves per step |
//! | [`BranchAndBound::exact`] | the same optimal value, proven | a small fraction of the tree; no limit |
//! | [`BranchAndBound::bounded`] | the best plan within a node limit; says whether it is proven optimal | at most the limit (plus one dive) |
//!
//! The policy's default, `solver = "branch-and-bound"`, is [`BranchAndBound::bounded`] with
//! a safety limit far above what the paper's scenarios need
//! ([`DEFAULT_SAFETY_NODE_LIMIT`](crate::DEFAULT_SAFETY_NODE_LIMIT)): exact in practice,
//! and never unbounded.

//!
//! Tie-breaking is deterministic. The exhaustive tree visits children in the order of
//! [`Motion::moves`](seek_core::Motion::moves) and replaces its incumbent only on a strictly
//! greater value, so among equal values it returns the first plan in that lexicographic
//! order. Branch and bound returns the first plan it finds within a relative `1e-13` of the
//! optimum, visiting children in decreasing order of their bound (equal bounds in move
//! order); among exact ties that may be another plan than the exhaustive tree's, of the same
//! value.

mod beam;
mod bounds;
mod branch_bound;
mod exhaustive;
mod tour;
mod transposition;

#[cfg(test)]
mod tests;

use std::fmt::Debug;
use std::sync::Arc;

use seek_core::Cell;

pub use branch_bound::BranchAndBound;
pub use exhaustive::Exhaustive;

use crate::problem::Problem;

/// The result of a solver: a plan of `problem.horizon()` steps and its objective.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// The cells `x_1, ..., x_I`.
    pub steps: Vec<Cell>,
    /// `J` of the plan, as the solver summed it (equal to
    /// [`Problem::objective`](crate::Problem::objective) of `steps`, bit for bit).
    pub value: f64,
    /// Whether the solver proved that no plan has a greater value (up to its tolerance).
    pub proven_optimal: bool,
    /// Search-tree nodes entered (the root and every partial plan, leaves included; for
    /// branch and bound also the partial plans its pilot beam evaluated).
    pub nodes: u64,
}

/// A solver of the MPC problem (11).
pub trait Solver: Send + Sync + Debug {
    /// The best plan the solver finds for `problem`. Every problem has a plan (staying or
    /// moving is always possible on a grid), so a solver always returns one.
    fn solve(&self, problem: &Problem) -> Solution;
}

impl<S: Solver + ?Sized> Solver for Arc<S> {
    fn solve(&self, problem: &Problem) -> Solution {
        (**self).solve(problem)
    }
}

impl<S: Solver + ?Sized> Solver for Box<S> {
    fn solve(&self, problem: &Problem) -> Solution {
        (**self).solve(problem)
    }
}

/// The plan of a path of nodes.
fn cells(problem: &Problem, path: &[u32]) -> Vec<Cell> {
    path.iter().map(|&n| problem.cell(n as usize)).collect()
}
