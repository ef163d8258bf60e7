//! One instance of the MPC problem (11): a start cell, a horizon, the motion model and the
//! reward tables of every term, over the cells of the planning window.

use seek_core::{Cell, Grid, Motion, ParamError};
use seek_policy::{Error, Result};

use crate::reward::{RewardTables, Window};

/// The MPC problem (11) of one planning window, ready for a [`Solver`](crate::Solver):
///
/// `max over x_1..x_I of  sum_i step(x_i, n_i) + terminal(x_I)`, each `x_i` one move of the
/// motion model from `x_{i-1}`, `x_0` the robot's cell, and `n_i` the number of earlier
/// steps of the plan in `x_i` (the trajectory's visits are already in the tables).
///
/// Cells are addressed by *node*, their index in the window (`0..node_count()`), so solvers
/// work on small dense arrays. Every plan of `I` steps stays in the window, so the solvers
/// only ever see nodes.
#[derive(Debug, Clone)]
pub struct Problem {
    grid: Grid,
    motion: Motion,
    start: Cell,
    horizon: usize,
    window: Window,
    start_node: usize,
    max_successors: usize,
    successors: Vec<u32>,
    successor_count: Vec<u8>,
    step: Vec<f64>,
    terminal: Vec<f64>,
}

impl Problem {
    /// The problem of `tables` under `motion`.
    ///
    /// # Errors
    /// [`Error::Param`] (`reward`) if a term left a reward that is NaN or infinite;
    /// [`Error::InvalidPlan`] if no move leaves the robot's cell (a 1 x 1 grid without
    /// staying).
    pub fn new(motion: Motion, tables: RewardTables) -> Result<Self> {
        let grid = tables.grid();
        let start = tables.start();
        let horizon = tables.horizon();
        let n = tables.len();
        let bad = |v: &f64| !v.is_finite();
        for i in 0..n {
            let cell = tables.cell(i);
            let terminal = tables.terminal(i);
            let step = (0..horizon).map(|j| tables.step(i, j)).find(bad);
            if let Some(v) = step.or(bad(&terminal).then_some(terminal)) {
                return Err(Error::Param(ParamError::new(
                    "reward",
                    format!("{v} in {cell}"),
                    "must be finite",
                )));
            }
        }
        let start_node = tables
            .index(start)
            .expect("the window holds the robot's cell");
        let max_successors = motion.max_successors();
        let mut successors = vec![0u32; n * max_successors];
        let mut successor_count = vec![0u8; n];
        for i in 0..n {
            let cell = tables.cell(i);
            let mut k = 0;
            for (_, next) in motion.successors(grid, cell) {
                if let Some(j) = tables.index(next) {
                    successors[i * max_successors + k] = j as u32;
                    k += 1;
                }
            }
            successor_count[i] = k as u8;
        }
        if successor_count[start_node] == 0 {
            return Err(Error::InvalidPlan(format!(
                "no move leaves {start}: a 1 x 1 grid needs staying allowed"
            )));
        }
        let (window, step, terminal) = tables.into_parts();
        Ok(Self {
            grid,
            motion,
            start,
            horizon,
            window,
            start_node,
            max_successors,
            successors,
            successor_count,
            step,
            terminal,
        })
    }

    /// The grid.
    #[must_use]
    pub fn grid(&self) -> Grid {
        self.grid
    }

    /// The move set.
    #[must_use]
    pub fn motion(&self) -> Motion {
        self.motion
    }

    /// The robot's cell `x_0`.
    #[must_use]
    pub fn start(&self) -> Cell {
        self.start
    }

    /// The number of steps `I` of every plan.
    #[must_use]
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// Number of nodes (cells of the window).
    #[must_use]
    pub fn node_count(&self) -> usize {
        self.terminal.len()
    }

    /// The node of the robot's cell.
    #[must_use]
    pub fn start_node(&self) -> usize {
        self.start_node
    }

    /// The cell of a node.
    #[must_use]
    #[inline]
    pub fn cell(&self, node: usize) -> Cell {
        self.window.cell(node)
    }

    /// The node of a cell, if it lies in the window.
    #[must_use]
    #[inline]
    pub fn node(&self, cell: Cell) -> Option<usize> {
        self.window.index(cell)
    }

    /// The nodes one step reaches from `node`, in the tie-breaking order of
    /// [`Motion::moves`] (stay first when allowed).
    #[must_use]
    #[inline]
    pub fn successors(&self, node: usize) -> &[u32] {
        let start = node * self.max_successors;
        &self.successors[start..start + usize::from(self.successor_count[node])]
    }

    /// The step reward of arriving in `node` after `earlier` earlier steps of the plan
    /// there (`earlier < horizon`).
    #[must_use]
    #[inline]
    pub fn step_reward(&self, node: usize, earlier: usize) -> f64 {
        self.step[node * self.horizon + earlier]
    }

    /// The step rewards of `node` for `earlier = 0..horizon`.
    #[must_use]
    #[inline]
    pub fn step_rewards(&self, node: usize) -> &[f64] {
        &self.step[node * self.horizon..(node + 1) * self.horizon]
    }

    /// The terminal reward of ending in `node`.
    #[must_use]
    #[inline]
    pub fn terminal_reward(&self, node: usize) -> f64 {
        self.terminal[node]
    }

    /// Fewest steps between two nodes under the motion model.
    #[must_use]
    #[inline]
    pub fn steps_between(&self, a: usize, b: usize) -> usize {
        self.motion.steps_between(self.cell(a), self.cell(b))
    }

    /// The objective `J` of a plan, or `None` if the plan does not have exactly `horizon`
    /// steps or leaves the motion model or the grid.
    #[must_use]
    pub fn objective(&self, steps: &[Cell]) -> Option<f64> {
        if steps.len() != self.horizon {
            return None;
        }
        let mut earlier = vec![0usize; self.node_count()];
        let mut at = self.start;
        let mut value = 0.0;
        for &next in steps {
            if !self.motion.is_step(at, next) || self.grid.check(next).is_err() {
                return None;
            }
            let node = self.node(next)?;
            value += self.step_reward(node, earlier[node]);
            earlier[node] += 1;
            at = next;
        }
        Some(value + self.terminal_reward(self.node(at)?))
    }
}
