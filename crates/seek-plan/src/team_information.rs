//! The information of a team's closing measurements (`team_information`, `docs/teams.md`).
//!
//! A round ends with every robot measuring at its window's last cell. Scored as a hit (a
//! count of at least one) or none, with `p_theta(x) = 1 - p(0 | R_theta(x))`, the
//! measurements at the end cells `E` carry, about the source,
//!
//! ```text
//! I(E) = H(Z_E) - sum_(x in E) E_theta h(p_theta(x))
//! ```
//!
//! bits (the outcomes are independent given the source; `h` is the binary entropy). By the
//! chain rule `I(E) = sum_r G(e_r | e_1, ..., e_(r-1))` with the gain
//!
//! ```text
//! G(x | E) = H(Z_x | Z_E) - E_theta h(p_theta(x)),
//! ```
//!
//! so a term `w G(x_I | the other robots' ends)` in each robot's terminal reward adds
//! `w I(E)` to the team's objective whatever the robots' order, and a robot's best response
//! to its teammates is still its own problem (11) with a terminal table of its own: the
//! objective stays a potential of the best responses (`team.rs`). A second robot that ends in a
//! teammate's cell gains less than the first (its measurement asks the same question again,
//! only its noise is new; tested against the definition); the expected rate of the paper's
//! terminal reward pays both alike.

use std::cell::RefCell;
use std::collections::HashMap;

use seek_bayes::ObservationModel;
use seek_core::{Cell, Grid, math};
use seek_policy::SearchState;

/// The most teammates' ends a robot's gain is conditioned on: its nearest ones (module
/// docs). The joint outcomes of `E` number `2^|E|`, each a sum over the belief's support for
/// every end cell of every response, so a team of more than `MAX_ENDS + 1` robots has its
/// information approximated robot by robot.
pub(crate) const MAX_ENDS: usize = 4;

/// The belief's mass left out of the sums (its least probable cells), so that a broad belief
/// does not cost a sum over every cell of the grid for each end cell of each response.
pub(crate) const MASS_CUT: f64 = 1e-3;

/// The most source cells the sums run over: a broader support is coarsened to blocks of
/// `b x b` cells, each block's mass at its most probable cell, with `b` the smallest that
/// brings it under this (a broad belief early in a search; 2,048 cells keep a response's
/// terminal table at a few milliseconds on 101 x 101).
pub(crate) const MAX_SUPPORT: usize = 2048;

/// The belief's support and each end cell's hit probabilities, for one team decision.
#[derive(Debug)]
pub(crate) struct EndInformation<'m> {
    weight: f64,
    model: &'m ObservationModel,
    /// The most probable source cells holding all but [`MASS_CUT`] of the mass, in grid
    /// order, with their probabilities renormalised over them.
    support: Vec<(Cell, f64)>,
    /// `E_theta h(p_theta(x))` of the cells asked so far.
    noise: RefCell<HashMap<Cell, f64>>,
    /// `w G(x | E)` of the `(E, x)` asked so far (`E` in grid order): a converged round of
    /// best responses asks every robot's table again.
    gains: RefCell<HashMap<(Vec<Cell>, Cell), f64>>,
}

impl<'m> EndInformation<'m> {
    /// For the belief of `state`, with the weight `weight`.
    pub(crate) fn new(state: &SearchState<'m>, weight: f64) -> Self {
        let grid = state.model.grid();
        let mut cells: Vec<(Cell, f64)> = grid
            .cells()
            .map(|c| (c, state.posterior.prob(c)))
            .filter(|&(_, p)| p > 0.0)
            .collect();
        // Most probable first, ties in grid order, then cut at the mass kept.
        cells.sort_by(|a, b| {
            b.1.total_cmp(&a.1)
                .then(grid.index(a.0).cmp(&grid.index(b.0)))
        });
        let total: f64 = cells.iter().map(|c| c.1).sum();
        let mut kept = 0.0;
        let mut n = 0;
        while n < cells.len() && kept < (1.0 - MASS_CUT) * total {
            kept += cells[n].1;
            n += 1;
        }
        cells.truncate(n.max(1));
        cells.sort_by_key(|c| grid.index(c.0));
        if cells.len() > MAX_SUPPORT {
            cells = coarsened(grid, &cells, MAX_SUPPORT);
        }
        let kept: f64 = cells.iter().map(|c| c.1).sum();
        for c in &mut cells {
            c.1 /= kept;
        }
        Self {
            weight,
            model: state.model,
            support: cells,
            noise: RefCell::new(HashMap::new()),
            gains: RefCell::new(HashMap::new()),
        }
    }

    /// `p_theta(at)` over the support.
    fn hits(&self, at: Cell) -> Vec<f64> {
        let none = self.model.likelihoods(0, at);
        // The support is in grid order: one row of the table per run of a row's cells.
        let mut y = usize::MAX;
        let mut row: &[f64] = &[];
        self.support
            .iter()
            .map(|&(c, _)| {
                if c.y != y {
                    y = c.y;
                    row = none.row(y);
                }
                (1.0 - row[c.x]).clamp(0.0, 1.0)
            })
            .collect()
    }

    /// `E_theta h(p_theta(at))`, from `hits = p_theta(at)`.
    fn noise(&self, at: Cell, hits: &[f64]) -> f64 {
        *self.noise.borrow_mut().entry(at).or_insert_with(|| {
            self.support
                .iter()
                .zip(hits)
                .map(|(&(_, p), &q)| p * binary_entropy(q))
                .sum()
        })
    }

    /// The joint outcomes of the measurements at the teammates' `ends` (at most
    /// [`MAX_ENDS`] of them, the nearest to `robot`), ready for [`Given::gain`].
    pub(crate) fn given(&self, robot: Cell, ends: &[Cell]) -> Given<'_, 'm> {
        let mut ends = ends.to_vec();
        if ends.len() > MAX_ENDS {
            // Stable: among equally near ends, the first robots'.
            ends.sort_by_key(|e| e.manhattan(robot));
            ends.truncate(MAX_ENDS);
        }
        let grid = self.model.grid();
        ends.sort_by_key(|&e| grid.index(e));
        let n = self.support.len();
        // weights[j * n + k] = pi(theta_k) P(Z_E = j | theta_k), outcome j's bit q the end q's hit.
        let mut weights: Vec<f64> = self.support.iter().map(|c| c.1).collect();
        for &e in &ends {
            let hits = self.hits(e);
            let mut next = vec![0.0; 2 * weights.len()];
            let outcomes = weights.len() / n;
            for j in 0..outcomes {
                for k in 0..n {
                    let w = weights[j * n + k];
                    next[j * n + k] = w * (1.0 - hits[k]);
                    next[(j + outcomes) * n + k] = w * hits[k];
                }
            }
            weights = next;
        }
        let marginals = weights.chunks_exact(n).map(|w| w.iter().sum()).collect();
        Given {
            info: self,
            ends,
            weights,
            marginals,
        }
    }
}

/// [`EndInformation`] given the teammates' end cells.
#[derive(Debug)]
pub(crate) struct Given<'i, 'm> {
    info: &'i EndInformation<'m>,
    /// The teammates' ends conditioned on, in grid order.
    ends: Vec<Cell>,
    weights: Vec<f64>,
    /// `P(Z_E = j)`.
    marginals: Vec<f64>,
}

impl Given<'_, '_> {
    /// `w G(x | E)` (module docs), bits times the weight.
    pub(crate) fn gain(&self, x: Cell) -> f64 {
        let key = (self.ends.clone(), x);
        if let Some(&g) = self.info.gains.borrow().get(&key) {
            return g;
        }
        let g = self.compute(x);
        self.info.gains.borrow_mut().insert(key, g);
        g
    }

    fn compute(&self, x: Cell) -> f64 {
        let hits = self.info.hits(x);
        let n = hits.len();
        let mut conditional = 0.0;
        for (w, &pj) in self.weights.chunks_exact(n).zip(&self.marginals) {
            if pj <= 0.0 {
                continue;
            }
            let joint: f64 = w.iter().zip(&hits).map(|(a, b)| a * b).sum();
            conditional += pj * binary_entropy((joint / pj).clamp(0.0, 1.0));
        }
        self.info.weight * (conditional - self.info.noise(x, &hits)).max(0.0)
    }
}

/// `cells` (in grid order) in blocks of `b x b`, `b` the smallest that leaves at most
/// `max` blocks: each block's mass at its most probable cell (the first in grid
/// order among equals), in grid order.
fn coarsened(grid: Grid, cells: &[(Cell, f64)], max: usize) -> Vec<(Cell, f64)> {
    let mut b = 2;
    loop {
        let bw = grid.width().div_ceil(b);
        let mut blocks: Vec<Option<(Cell, f64, f64)>> = vec![None; bw * grid.height().div_ceil(b)];
        for &(c, p) in cells {
            let slot = &mut blocks[(c.y / b) * bw + c.x / b];
            match slot {
                Some((best, top, mass)) => {
                    *mass += p;
                    if p > *top {
                        (*best, *top) = (c, p);
                    }
                }
                None => *slot = Some((c, p, p)),
            }
        }
        let mut out: Vec<(Cell, f64)> = blocks
            .into_iter()
            .flatten()
            .map(|(c, _, m)| (c, m))
            .collect();
        if out.len() <= max {
            out.sort_by_key(|c| grid.index(c.0));
            return out;
        }
        b += 1;
    }
}

/// `h(q) = -q log2 q - (1 - q) log2 (1 - q)`.
fn binary_entropy(q: f64) -> f64 {
    let term = |p: f64| if p > 0.0 { -p * math::log2(p) } else { 0.0 };
    term(q) + term(1.0 - q)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_broad_support_is_coarsened_to_blocks_at_their_most_probable_cell() {
        let grid = Grid::new(5, 4).unwrap();
        // Every cell but (4, 3), mass 1 + x + 10 y.
        let cells: Vec<(Cell, f64)> = grid
            .cells()
            .filter(|&c| c != Cell::new(4, 3))
            .map(|c| (c, 1.0 + c.x as f64 + 10.0 * c.y as f64))
            .collect();
        // 19 cells: blocks of 2 x 2 leave 6 (3 columns, 2 rows), in grid order of the
        // blocks' most probable cells.
        let blocks = coarsened(grid, &cells, 6);
        let expected = [
            (Cell::new(1, 1), 1.0 + 2.0 + 11.0 + 12.0),
            (Cell::new(3, 1), 3.0 + 4.0 + 13.0 + 14.0),
            (Cell::new(4, 1), 5.0 + 15.0),
            (Cell::new(4, 2), 25.0),
            (Cell::new(1, 3), 21.0 + 22.0 + 31.0 + 32.0),
            (Cell::new(3, 3), 23.0 + 24.0 + 33.0 + 34.0),
        ];
        assert_eq!(blocks, expected);
        // Five blocks at most take blocks of 3 x 3: 2 columns, 2 rows.
        let three = coarsened(grid, &cells, 5);
        assert_eq!(three.len(), 4);
        let total: f64 = cells.iter().map(|c| c.1).sum();
        assert_eq!(three.iter().map(|c| c.1).sum::<f64>(), total);
        assert_eq!(
            three[0],
            (
                Cell::new(2, 2),
                1.0 + 2.0 + 3.0 + 11.0 + 12.0 + 13.0 + 21.0 + 22.0 + 23.0
            )
        );
    }

    #[test]
    fn binary_entropy_is_one_bit_at_a_half_and_none_at_the_ends() {
        assert!((binary_entropy(0.5) - 1.0).abs() < 1e-15);
        assert_eq!(binary_entropy(0.0), 0.0);
        assert_eq!(binary_entropy(1.0), 0.0);
        // h(1/4) = 2 - (3/4) log2 3.
        let h = 2.0 - 0.75 * math::log2(3.0);
        assert!((binary_entropy(0.25) - h).abs() < 1e-15);
    }
}
