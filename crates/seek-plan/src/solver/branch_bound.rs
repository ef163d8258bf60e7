//! Branch and bound: the exhaustive tree's optimum without the tree.

use crate::problem::Problem;
use crate::solver::beam::Beam;
use crate::solver::bounds::Bounds;
use crate::solver::tour::TourBound;
use crate::solver::transposition::{Key, Transpositions};
use crate::solver::{Solution, Solver, cells};

/// A subtree is pruned when its bound does not exceed the incumbent by more than this
/// fraction of `max(1, |incumbent|)`: far below the `1e-12` to which the result must match
/// the exhaustive tree, and above the rounding of the bounds' sums.
const PRUNE_TOLERANCE: f64 = 1e-13;

/// Partial plans per level of the pilot beam that seeds the incumbent.
const BEAM_WIDTH: usize = 32;

/// The tour bound is first built after this many nodes, and rebuilt each time the nodes
/// grow by [`TOUR_GROWTH`], with a budget of [`TOUR_WORK_PER_NODE`] table updates per
/// node entered so far, up to [`TOUR_MAX_WORK`]: its cost stays a fraction of the search's.
const TOUR_FIRST: u64 = 1024;
const TOUR_GROWTH: u64 = 8;
const TOUR_WORK_PER_NODE: u64 = 64;
const TOUR_MAX_WORK: u64 = 1 << 24;

/// The budget of the tour bound that the eager mode (tests) builds at the first node:
/// ample for small problems, and quick in a debug build.
const EAGER_TOUR_WORK: u64 = 1 << 18;

/// Depth-first branch and bound over the scenario tree.
///
/// Children are explored in decreasing order of their bound (equal bounds in the order of
/// [`Motion::moves`](seek_core::Motion::moves)), and a child is pruned when a bound does
/// not beat the incumbent: the dynamic-programming bound over (cell, remaining depth),
/// then the tour bound once built, then the decay-aware relaxation (see the bounds in the
/// module docs of [`solver`](crate::solver)). Every bound is admissible for any reward
/// term, so [`BranchAndBound::exact`] returns the exhaustive tree's optimal value (to
/// `1e-13` relative).
///
/// What makes the hard decisions (long horizons, posterior mass on a few nearby cells,
/// best plans that tour among them revisiting each with decaying rewards) tractable:
///
/// - a **transposition table** skips a partial plan when another one in the same state
///   (cell, steps left, visit counts) and of no smaller value has been searched: a plan's
///   value depends on its visit counts only, so tours that reach the same counts in
///   another order are searched once. Its size is bounded (at most 32 MiB); when full it
///   forgets states, which costs search, never correctness;
/// - a **pilot beam** (32 partial plans per level, ranked by the value of a greedy
///   completion) seeds the incumbent once the search has entered as many nodes as the
///   beam evaluates, so quick searches never pay for it; its candidates count as nodes;
/// - the **tour bound** (exact decay at the few cells of largest reward, exact travel
///   between them, every other step at a flat price) is built after 1024 nodes and
///   rebuilt larger each time the nodes grow eightfold, with a budget of table updates
///   proportional to the nodes so far, so its cost stays a fraction of the search's.
///
/// Everything is scheduled by node counts, never by time, so a solve is deterministic.
///
/// [`BranchAndBound::bounded`] stops after a node limit and returns its best plan so far,
/// with `proven_optimal = false` when the limit cut the search. The first plan (one dive to
/// a leaf) is always completed, so the limit may be exceeded by at most the horizon; the
/// pilot beam runs only if it fits within the limit. The policy's default solver (config
/// `solver = "branch-and-bound"`) is this bounded search with the safety limit
/// [`BlmpcParams::safety_node_limit`](crate::BlmpcParams::safety_node_limit), so that no
/// decision runs unbounded; [`BranchAndBound::exact`] has no limit at all.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BranchAndBound {
    node_limit: Option<u64>,
    /// Run the pilot beam and build the largest tour bound at the first nodes, for tests
    /// of small problems that the schedule would never reach.
    eager: bool,
}

impl BranchAndBound {
    /// The exact solver: searches until optimality is proven, however long that takes (see
    /// [`BranchAndBound::bounded`] for a cap on the work).
    #[must_use]
    pub const fn exact() -> Self {
        Self {
            node_limit: None,
            eager: false,
        }
    }

    /// The bounded solver: at most about `node_limit` nodes.
    #[must_use]
    pub const fn bounded(node_limit: u64) -> Self {
        Self {
            node_limit: Some(node_limit),
            eager: false,
        }
    }

    /// The same solver with the pilot beam and the largest tour bound at the first nodes.
    #[cfg(test)]
    pub(crate) const fn eager(self) -> Self {
        Self {
            eager: true,
            ..self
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
        // The beam evaluates at most this many candidates; it runs once the search has
        // entered as many nodes, and only if it fits within the limit.
        let beam_size = (BEAM_WIDTH * problem.motion().max_successors() * h) as u64;
        let limit = self.node_limit.unwrap_or(u64::MAX);
        let beam_at = if beam_size.saturating_mul(2) > limit {
            u64::MAX
        } else if self.eager {
            2
        } else {
            beam_size
        };
        let tour_at = if self.eager { 1 } else { TOUR_FIRST };
        let mut search = Search {
            problem,
            bounds: Bounds::new(problem),
            coords,
            caps: vec![UNKNOWN; problem.node_count()],
            table: Transpositions::default(),
            earlier: vec![0; problem.node_count()],
            path: vec![0; h],
            best_path: vec![0; h],
            best: f64::NEG_INFINITY,
            threshold: f64::NEG_INFINITY,
            nodes: 0,
            limit,
            cut: false,
            beam_at,
            tour: None,
            tour_at,
            tour_work_per_node: if self.eager {
                EAGER_TOUR_WORK
            } else {
                TOUR_WORK_PER_NODE
            },
            next_event: tour_at.min(beam_at),
            levels: vec![0; h + 1],
            excesses: vec![0.0; h + 1],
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

/// A cap not computed yet.
const UNKNOWN: u32 = u32::MAX;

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
    /// [`spent_after`] of every node, computed on first use ([`UNKNOWN`] until then: quick
    /// searches touch few nodes of the window).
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
    /// The node count at which the pilot beam runs (`u64::MAX` once it has).
    beam_at: u64,
    tour: Option<TourBound>,
    /// The node count at which the tour bound is next (re)built.
    tour_at: u64,
    /// Its budget of table updates per node entered.
    tour_work_per_node: u64,
    /// The smaller of `beam_at` and `tour_at`.
    next_event: u64,
    /// The tour bound's level index and total excess of `path[..d]`, at `d`.
    levels: Vec<usize>,
    excesses: Vec<f64>,
}

impl Search<'_> {
    /// Enters the partial plan `path[..depth]`, at `node`, of value `value`, whose visit
    /// counts hash to `counts`.
    fn visit(&mut self, node: usize, depth: usize, value: f64, counts: Key) {
        self.nodes += 1;
        if self.nodes >= self.next_event {
            self.events(depth);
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
            if self.caps[n] == UNKNOWN {
                self.caps[n] = spent_after(p, n);
            }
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
            let (level_step, spent) = self
                .tour
                .as_ref()
                .map_or((0, 0.0), |t| t.visit(n, self.earlier[n]));
            self.earlier[n] += 1;
            if left > 1 && self.best > f64::NEG_INFINITY {
                if let Some(tour) = &self.tour {
                    let toured = child_value
                        + tour.bound(
                            n,
                            self.coords[n],
                            left - 1,
                            self.levels[depth] + level_step,
                            &self.earlier,
                            self.excesses[depth] - spent,
                        );
                    if toured <= self.threshold {
                        self.table.insert(kid.state, left - 1, child_value);
                        self.earlier[n] -= 1;
                        continue;
                    }
                }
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
            self.levels[depth + 1] = self.levels[depth] + level_step;
            self.excesses[depth + 1] = self.excesses[depth] - spent;
            self.visit(n, depth + 1, child_value, kid.counts);
            self.earlier[n] -= 1;
            if self.cut {
                return;
            }
        }
    }

    /// What is due at this node count, entering `path[..depth]`: the pilot beam, a
    /// (re)build of the tour bound.
    fn events(&mut self, depth: usize) {
        if self.nodes >= self.beam_at {
            self.beam_at = u64::MAX;
            self.seed();
        }
        if self.nodes >= self.tour_at {
            let work = self
                .nodes
                .saturating_mul(self.tour_work_per_node)
                .min(TOUR_MAX_WORK);
            self.tour_at = if work < TOUR_MAX_WORK {
                self.nodes.saturating_mul(TOUR_GROWTH)
            } else {
                u64::MAX
            };
            let work = usize::try_from(work).unwrap_or(usize::MAX);
            if let Some(tour) = TourBound::new(self.problem, work, self.tour.as_ref()) {
                // The level and excess of every prefix of the current path, which the
                // search backtracks through.
                let mut counts = vec![0u32; self.problem.node_count()];
                (self.levels[0], self.excesses[0]) = tour.empty();
                for (i, &node) in self.path[..depth].iter().enumerate() {
                    let node = node as usize;
                    let (step, spent) = tour.visit(node, counts[node]);
                    counts[node] += 1;
                    self.levels[i + 1] = self.levels[i] + step;
                    self.excesses[i + 1] = self.excesses[i] - spent;
                }
                self.tour = Some(tour);
            }
        }
        self.next_event = self.beam_at.min(self.tour_at);
    }

    /// Runs the pilot beam and takes its plan if it beats the incumbent.
    fn seed(&mut self) {
        for (node, cap) in self.caps.iter_mut().enumerate() {
            if *cap == UNKNOWN {
                *cap = spent_after(self.problem, node);
            }
        }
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
