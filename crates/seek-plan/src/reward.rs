//! The terms of the MPC objective `J_k` (problem 11) and the tables they fill.
//!
//! Every term adds, once per decision, into [`RewardTables`]: a step reward for arriving in
//! each cell of the planning window after a given number of earlier visits, and a terminal
//! reward for ending the window in each cell. The solvers only ever read the tables, so a
//! user's term costs nothing in the search and keeps the fast solver exact (its bounds are
//! computed from the tables, not assumed).
//!
//! | term | adds | paper |
//! |---|---|---|
//! | [`DetectionReward`] | `pi_k(x_i) beta(x_i, m(x_i))` per step | eq. (2), problem (11) |
//! | [`TerminalReward`] | `lambda T(x_I)`, `T` the expected-rate map | problem (11) |
//! | [`InformationReward`] | `y q(x_I)` with `y = 1`, `q = weight H(pi_k)` | problem (5), section IV.B |

use std::borrow::Cow;
use std::fmt::Debug;
use std::sync::Arc;

use seek_bayes::GridMap;

use seek_core::{Cell, Grid, VisitCounts};
use seek_policy::{Result, SearchState};

use crate::detection::DetectionFunction;

/// What a reward term may use to fill the tables of one planning window.
#[derive(Debug, Clone, Copy)]
pub struct Decision<'a> {
    /// What the robot knows: posterior `pi_k`, models, its cell, its visits, costs, budget.
    pub state: &'a SearchState<'a>,
    /// The window's number of steps `I` (eq. 10, cut by the budget).
    pub horizon: usize,
    /// `H(pi_k)` in the unit of the policy's `horizon_entropy`.
    pub entropy: f64,
    /// The expected-rate map of the state, when the caller has it already (a team's
    /// decision builds one problem per robot on one belief); terms read it through
    /// [`Decision::expected_rate_map`].
    pub expected_rate: Option<&'a GridMap>,
}

impl Decision<'_> {
    /// The expected-rate map `T` of the state ([`SearchState::expected_rate_map`]), computed
    /// unless the decision carries it.
    ///
    /// # Errors
    /// As [`SearchState::expected_rate_map`].
    pub fn expected_rate_map(&self) -> Result<Cow<'_, GridMap>> {
        match self.expected_rate {
            Some(map) => Ok(Cow::Borrowed(map)),
            None => Ok(Cow::Owned(self.state.expected_rate_map()?)),
        }
    }
}

/// A term of the MPC objective `J_k`, summed with the others (problem 11).
///
/// `accumulate` is called once per decision and adds the term's rewards into the tables with
/// [`RewardTables::add_step`] and [`RewardTables::add_terminal`]; anything expensive (a rate
/// map, a distance transform) is computed there, once.
///
/// # Example: a distance penalty
/// ```
/// use seek_plan::{Decision, RewardTables, RewardTerm};
///
/// /// `-weight * |x_I - MAP|`: prefer windows that end near the most probable cell.
/// #[derive(Debug)]
/// struct EndNearMap {
///     weight: f64,
/// }
///
/// impl RewardTerm for EndNearMap {
///     fn accumulate(&self, d: &Decision<'_>, t: &mut RewardTables) -> seek_policy::Result<()> {
///         let map = d.state.posterior.map_cell();
///         t.add_terminal(|cell| -self.weight * cell.euclidean(map));
///         Ok(())
///     }
/// }
/// ```
pub trait RewardTerm: Send + Sync + Debug {
    /// Adds this term's rewards for the window of `decision` into `tables`.
    ///
    /// # Errors
    /// Whatever the term cannot compute (an estimator error, say); the decision fails then.
    fn accumulate(&self, decision: &Decision<'_>, tables: &mut RewardTables) -> Result<()>;
}

impl<T: RewardTerm + ?Sized> RewardTerm for Arc<T> {
    fn accumulate(&self, decision: &Decision<'_>, tables: &mut RewardTables) -> Result<()> {
        (**self).accumulate(decision, tables)
    }
}

/// The rewards of one planning window, over the cells it can reach.
///
/// The window is the square of side `2 I + 1` around the robot's cell, cut by the grid;
/// every cell a plan of `I` steps can visit lies in it. For each of its cells `x` the tables
/// hold the step reward of arriving in `x` after `j = 0 .. I-1` earlier visits in the plan
/// (on top of the visits of the trajectory so far), and the terminal reward of ending there.
#[derive(Debug, Clone)]
pub struct RewardTables {
    grid: Grid,
    start: Cell,
    horizon: usize,
    window: Window,
    base_visits: Vec<u32>,
    step: Vec<f64>,
    terminal: Vec<f64>,
}

impl RewardTables {
    /// Zero tables for a window of `horizon` steps from `start`; `visits` are the
    /// trajectory's visit counts (the robot's current cell included), on `grid`.
    ///
    /// `start` must be a cell of `grid` and `horizon` at least 1.
    #[must_use]
    pub fn new(grid: Grid, start: Cell, horizon: usize, visits: &VisitCounts) -> Self {
        let horizon = horizon.max(1);
        let x0 = start.x.saturating_sub(horizon);
        let y0 = start.y.saturating_sub(horizon);
        let x1 = (start.x + horizon).min(grid.width() - 1);
        let y1 = (start.y + horizon).min(grid.height() - 1);
        let (width, height) = (x1 - x0 + 1, y1 - y0 + 1);
        let cells = width * height;
        let mut base_visits = Vec::with_capacity(cells);
        for y in y0..=y1 {
            for x in x0..=x1 {
                base_visits.push(visits.get(Cell::new(x, y)));
            }
        }
        Self {
            grid,
            start,
            horizon,
            window: Window {
                x0,
                y0,
                width,
                height,
            },
            base_visits,
            step: vec![0.0; cells * horizon],
            terminal: vec![0.0; cells],
        }
    }

    /// The grid.
    #[must_use]
    pub fn grid(&self) -> Grid {
        self.grid
    }

    /// The robot's cell `x_0`.
    #[must_use]
    pub fn start(&self) -> Cell {
        self.start
    }

    /// The window's number of steps `I`.
    #[must_use]
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// Number of cells in the window.
    #[must_use]
    pub fn len(&self) -> usize {
        self.terminal.len()
    }

    /// Always false: the window holds at least the robot's cell.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The cells of the window, in window order (`x` fastest).
    pub fn cells(&self) -> impl ExactSizeIterator<Item = Cell> + '_ {
        (0..self.len()).map(|i| self.cell(i))
    }

    /// The cell of window index `i`.
    #[must_use]
    #[inline]
    pub fn cell(&self, i: usize) -> Cell {
        self.window.cell(i)
    }

    /// The window index of `cell`, if it lies in the window.
    #[must_use]
    #[inline]
    pub fn index(&self, cell: Cell) -> Option<usize> {
        self.window.index(cell)
    }

    /// Visits of window cell `i` over the trajectory so far.
    #[must_use]
    pub fn base_visits(&self, i: usize) -> u32 {
        self.base_visits[i]
    }

    /// Adds `f(x, n)` to the step reward of arriving in `x` when the robot has been there
    /// `n` times before (`n = m(x) - 1`: the trajectory's visits plus the plan's earlier
    /// steps), for every cell of the window and every `n` a plan can produce.
    pub fn add_step(&mut self, mut f: impl FnMut(Cell, u32) -> f64) {
        let h = self.horizon;
        for i in 0..self.len() {
            let cell = self.cell(i);
            let base = self.base_visits[i];
            for (j, slot) in self.step[i * h..(i + 1) * h].iter_mut().enumerate() {
                *slot += f(cell, base.saturating_add(j as u32));
            }
        }
    }

    /// Adds `f(x)` to the terminal reward of ending the window in `x`, for every cell of
    /// the window.
    pub fn add_terminal(&mut self, mut f: impl FnMut(Cell) -> f64) {
        for i in 0..self.len() {
            let cell = self.cell(i);
            self.terminal[i] += f(cell);
        }
    }

    /// The step reward of arriving in window cell `i` after `j` earlier visits in the plan.
    #[must_use]
    #[inline]
    pub fn step(&self, i: usize, j: usize) -> f64 {
        self.step[i * self.horizon + j]
    }

    /// The terminal reward of window cell `i`.
    #[must_use]
    #[inline]
    pub fn terminal(&self, i: usize) -> f64 {
        self.terminal[i]
    }

    /// The window, the step table and the terminal table.
    pub(crate) fn into_parts(self) -> (Window, Vec<f64>, Vec<f64>) {
        (self.window, self.step, self.terminal)
    }
}

/// The rectangle of grid cells a window covers, cells numbered row by row from `(x0, y0)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Window {
    x0: usize,
    y0: usize,
    width: usize,
    height: usize,
}

impl Window {
    /// The cell of index `i`.
    #[inline]
    pub(crate) fn cell(&self, i: usize) -> Cell {
        Cell::new(self.x0 + i % self.width, self.y0 + i / self.width)
    }

    /// The index of `cell`, if it lies in the window.
    #[inline]
    pub(crate) fn index(&self, cell: Cell) -> Option<usize> {
        let (x, y) = (cell.x.checked_sub(self.x0)?, cell.y.checked_sub(self.y0)?);
        (x < self.width && y < self.height).then_some(y * self.width + x)
    }
}

/// The detection reward `pi_k(x_i) beta(x_i, m(x_i))` of every step (eq. 2, problem 11):
/// the chance that the step finds the source, under the posterior and the detection
/// function.
#[derive(Debug, Clone)]
pub struct DetectionReward {
    detection: Arc<dyn DetectionFunction>,
}

impl DetectionReward {
    /// With detection function `beta`.
    #[must_use]
    pub fn new(detection: Arc<dyn DetectionFunction>) -> Self {
        Self { detection }
    }

    /// The detection function.
    #[must_use]
    pub fn detection(&self) -> &Arc<dyn DetectionFunction> {
        &self.detection
    }
}

impl RewardTerm for DetectionReward {
    fn accumulate(&self, decision: &Decision<'_>, tables: &mut RewardTables) -> Result<()> {
        let posterior = decision.state.posterior;
        tables.add_step(|cell, earlier| {
            let p = posterior.prob(cell);
            if p > 0.0 {
                p * self.detection.beta(cell, earlier.saturating_add(1))
            } else {
                0.0
            }
        });
        Ok(())
    }
}

/// The terminal reward `lambda T(x_I)` of problem (11), `T(x) = E_{theta ~ pi_k} R_theta(x)`
/// the expected-rate map of the estimator: the paper's stand-in for the terminal
/// constraint "end at the source" of problem (5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TerminalReward {
    lambda: f64,
}

impl TerminalReward {
    /// With weight `lambda` (the paper: 0.8, "often chosen from 0.6 ~ 1.5").
    #[must_use]
    pub fn new(lambda: f64) -> Self {
        Self { lambda }
    }

    /// The weight.
    #[must_use]
    pub fn lambda(&self) -> f64 {
        self.lambda
    }
}

impl RewardTerm for TerminalReward {
    fn accumulate(&self, decision: &Decision<'_>, tables: &mut RewardTables) -> Result<()> {
        if self.lambda == 0.0 {
            return Ok(());
        }
        // With unknown source parameters, the expectation over them too (SPEC section 13).
        let t = decision.expected_rate_map()?;
        tables.add_terminal(|cell| self.lambda * t.get(cell));
        Ok(())
    }
}

/// The information reward `y q(x)` of problem (5) for the measurement that closes the
/// window (`y = 1` at `x_I`), with `q = weight * H(pi_k)` (section IV.B: `q ~ H`).
///
/// `q` is the same for every end cell, so this term shifts `J_k` without changing the plan;
/// problem (11) leaves it out, and so does [`BlmpcPolicy`](crate::BlmpcPolicy) unless it is
/// added with [`BlmpcPolicy::with_term`](crate::BlmpcPolicy::with_term) or named in a
/// configuration's `terms` (`{ term = "information", weight = 1.0 }`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InformationReward {
    weight: f64,
}

impl InformationReward {
    /// With `q = weight * H(pi_k)`.
    #[must_use]
    pub fn new(weight: f64) -> Self {
        Self { weight }
    }

    /// The weight.
    #[must_use]
    pub fn weight(&self) -> f64 {
        self.weight
    }
}

impl RewardTerm for InformationReward {
    fn accumulate(&self, decision: &Decision<'_>, tables: &mut RewardTables) -> Result<()> {
        let q = self.weight * decision.entropy;
        tables.add_terminal(|_| q);
        Ok(())
    }
}
