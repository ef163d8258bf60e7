//! Branch and bound: the exhaustive tree's optimum without the tree.

use crate::problem::Problem;
use crate::solver::beam::Beam;
use crate::solver::bounds::Bounds;
use crate::solver::transposition::{Key, Transpositions};
use crate::solver::{Solution, Solver, cells};

/// A subtree is pruned when its bound does not exceed the incumbent by more than this
/// fraction of `max(1, |incumbent|)`: far below the `1e-12` to which the result must match
/// the exhaustive tree, and above the rounding of the bounds' sums.
const PRUNE_TOLERANCE: f64 = 1e-13;

/// Partial plans per level of the pilot beam that seeds the incumbent.
const BEAM_WIDTH: usize = 32;

/// Depth-first branch and bound over the scenario tree.
///
/// Children are explored in decreasing order of their bound (equal bounds in the order of
/// [`Motion::moves`](seek_core::Motion::moves)), and a child is pruned when its bound does
/// not beat the incumbent: first the dynamic-programming bound over (cell, remaining
/// depth), then the decay-aware relaxation (see the bounds in the module docs of
/// [`solver`](crate::solver)). Both bounds are admissible for any reward term, so
/// [`BranchAndBound::exact`] returns the exhaustive tree's optimal value (to `1e-13`
/// relative).
///
/// When the first dive leaves work to do, a pilot beam search (32 partial plans per level,
/// ranked by the value of a greedy completion) seeds a better incumbent; it runs once the
/// search has entered as many nodes as the beam will evaluate, so it at most doubles the
/// work of a search that would have ended soon, and its candidates count as nodes.
///
/// A transposition table skips a partial plan when another one in the same state (cell,
/// steps left, visit counts) and of no smaller value has been searched: the value of a
/// plan depends on its visit counts only, so tours that reach the same counts in another
/// order are searched once. The table has a bounded size (at most 32 MiB) and forgets
/// states when full, which costs search, never correctness.
///
/// [`BranchAndBound::bounded`] stops after a node limit and returns its best plan so far,
/// with `proven_optimal = false` when the limit cut the search. The first plan (one dive to
/// a leaf) is always completed, so the limit may be exceeded by at most the horizon.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BranchAndBound {
    node_limit: Option<u64>,
}

impl BranchAndBound {
    /// The exact solver: searches until optimality is proven.
    #[must_use]
    pub const fn exact() -> Self {
        Self { node_limit: None }
    }

    /// The bounded solver: at most about `node_limit` nodes.
    #[must_use]
    pub const fn bounded(node_limit: u64) -> Self {
        Self {
            node_limit: Some(node_limit),
        }
    }

    /// The node limit, if any.
    #[must_use]
    pub fn node_limit(&self) -> Option<u64> {
        self.node_limit
    }
}

impl Default for BranchAndBound {
    fn default() -> Self {
        Self::exact()
    }
}

impl Solver for BranchAndBound {
    fn solve(&self, problem: &Problem) -> Solution {
        let h = problem.horizon();
        let start = problem.cell(problem.start_node());
        let coords = (0..problem.node_count())
            .map(|x| {
                let c = problem.cell(x);
                (c.x as i32 - start.x as i32, c.y as i32 - start.y as i32)
            })
            .collect();
        let mut search = Search {
            problem,
            bounds: Bounds::new(problem),
            coords,
            caps: (0..problem.node_count())
                .map(|x| spent_after(problem, x))
                .collect(),
            table: Transpositions::default(),
            earlier: vec![0; problem.node_count()],
            path: vec![0; h],
            best_path: vec![0; h],
            best: f64::NEG_INFINITY,
            threshold: f64::NEG_INFINITY,
            nodes: 0,
            limit: self.node_limit.unwrap_or(u64::MAX),
            cut: false,
            beam_at: (BEAM_WIDTH * problem.motion().max_successors() * h) as u64,
        };
        search.visit(problem.start_node(), 0, 0.0, Key::EMPTY);
        Solution {
            steps: cells(problem, &search.best_path),
            value: search.best,
            proven_optimal: !search.cut,
            nodes: search.nodes,
        }
    }
}

/// The plan visits of `node` after which every further visit is worth exactly zero (one
/// past its last nonzero step reward): more visits change neither a plan's value nor any
/// completion, so the transposition table does not tell them apart.
fn spent_after(p: &Problem, node: usize) -> u32 {
    p.step_rewards(node)
        .iter()
        .rposition(|&r| r != 0.0)
        .map_or(0, |j| j as u32 + 1)
}

/// A child of a search node: its bound, cell, step reward, and hashes.
#[derive(Debug, Clone, Copy, Default)]
struct Child {
    bound: f64,
    node: u32,
    reward: f64,
    /// The hash of the plan's visit counts with the child.
    counts: Key,
    /// The key of the child's state.
    state: Key,
}

struct Search<'a> {
    problem: &'a Problem,
    bounds: Bounds,
    coords: Vec<(i32, i32)>,
    /// [`spent_after`] of every node.
    caps: Vec<u32>,
    table: Transpositions,
    earlier: Vec<u32>,
    path: Vec<u32>,
    best_path: Vec<u32>,
    best: f64,
    /// `best` plus the pruning tolerance: bounds at or below it are pruned.
    threshold: f64,
    nodes: u64,
    limit: u64,
    cut: bool,
    /// The node count at which the pilot beam runs.
    beam_at: u64,
}

impl Search<'_> {
    /// Enters the partial plan `path[..depth]`, at `node`, of value `value`, whose visit
    /// counts hash to `counts`.
    fn visit(&mut self, node: usize, depth: usize, value: f64, counts: Key) {
        self.nodes += 1;
        if self.nodes == self.beam_at {
            self.seed();
        }
        let p = self.problem;
        let left = p.horizon() - depth;
        if left == 0 {
            let total = value + p.terminal_reward(node);
            if total > self.best {
                self.best = total;
                self.threshold = total + PRUNE_TOLERANCE * total.abs().max(1.0);
                self.best_path.copy_from_slice(&self.path);
            }
            return;
        }
        // Children with their step reward and dynamic-programming bound, best bound first
        // (insertion sort: stable, so equal bounds keep the move order), less those whose
        // state the table shows searched. Siblings are in different states, and so is
        // everything below them, so all the lookups can be made here, where they overlap.
        let hot_cell = self.bounds.hot();
        let mut kids = [Child::default(); 9];
        let mut count = 0;
        for &next in p.successors(node) {
            let n = next as usize;
            let earlier = self.earlier[n];
            let r = p.step_reward(n, earlier as usize);
            let hot = self.earlier[hot_cell] + u32::from(n == hot_cell);
            let bound = value + r + self.bounds.dp(n, left - 1, hot);
            let child_counts = if earlier < self.caps[n] {
                counts.with_visit(n, earlier)
            } else {
                counts
            };
            let state = child_counts.at(n, left - 1);
            if left > 1 && self.table.dominated(state, value + r) {
                continue;
            }
            let mut i = count;
            while i > 0 && kids[i - 1].bound < bound {
                kids[i] = kids[i - 1];
                i -= 1;
            }
            kids[i] = Child {
                bound,
                node: next,
                reward: r,
                counts: child_counts,
                state,
            };
            count += 1;
        }
        for kid in &kids[..count] {
            if kid.bound <= self.threshold {
                break; // sorted: every later child is pruned too
            }
            if self.nodes >= self.limit && self.best > f64::NEG_INFINITY {
                self.cut = true;
                return;
            }
            let n = kid.node as usize;
            let child_value = value + kid.reward;
            self.earlier[n] += 1;
            if left > 1 && self.best > f64::NEG_INFINITY {
                let relaxed = child_value
                    + self
                        .bounds
                        .relaxation(p, n, self.coords[n], left - 1, &self.earlier);
                if relaxed <= self.threshold {
                    // Pruned against today's incumbent, so against every later one: a
                    // later plan in this state is pruned by the table, for less.
                    self.table.insert(kid.state, left - 1, child_value);
                    self.earlier[n] -= 1;
                    continue;
                }
            }
            if left > 1 {
                self.table.insert(kid.state, left - 1, child_value);
            }
            self.path[depth] = kid.node;
            self.visit(n, depth + 1, child_value, kid.counts);
            self.earlier[n] -= 1;
            if self.cut {
                return;
            }
        }
    }

    /// Runs the pilot beam and takes its plan if it beats the incumbent.
    fn seed(&mut self) {
        let mut beam = Beam {
            problem: self.problem,
            bounds: &mut self.bounds,
            coords: &self.coords,
            caps: &self.caps,
        };
        let (found, evaluated) = beam.search(BEAM_WIDTH, self.threshold);
        self.nodes += evaluated;
        if let Some(found) = found.filter(|f| f.value > self.best) {
            self.best = found.value;
            self.threshold = found.value + PRUNE_TOLERANCE * found.value.abs().max(1.0);
            self.best_path.copy_from_slice(&found.path);
        }
    }
}
