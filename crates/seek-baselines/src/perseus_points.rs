//! The belief points of Perseus's solve: every belief of simulated searches in belief space
//! (the module docs of `perseus.rs` say how they are drawn).

use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use seek_bayes::Posterior;
use seek_core::{Cell, VisitCounts};
use seek_policy::{Policy, SearchState};

use crate::SpaceAwareInfotaxis;
use crate::perseus::{Decision, FirstMeasurement, PerseusParams, Solution};

/// The belief points of the simulated searches (the `perseus` module's docs): `(robot cell index, belief)`,
/// and the indices of each search's first point.
pub(crate) fn collect_beliefs(
    params: &PerseusParams,
    state: &SearchState<'_>,
    round: usize,
    guide: &Guide<'_>,
    points: &mut Vec<(usize, Vec<f64>)>,
    firsts: &mut Vec<usize>,
) -> seek_policy::Result<()> {
    let model = state.model;
    let grid = model.grid();
    let start = state.robot;
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    rng.set_stream(u64::MAX - round as u64);
    let visits = VisitCounts::new(grid);
    let prior = Posterior::uniform_except(grid, &[start])?;
    for _ in 0..params.episodes {
        let mut belief = prior.clone();
        let predictive = belief.predictive(model, start)?;
        let z0 = match params.first_measurement {
            FirstMeasurement::Any => draw(&predictive, 0, &mut rng),
            FirstMeasurement::Positive => draw(&predictive, 1, &mut rng),
        };
        belief.update(model, start, z0)?;
        let mut at = start;
        firsts.push(points.len());
        for step in 0..params.max_steps {
            points.push((grid.index(at), normalised(&belief)));
            let here = SearchState::new(model, state.motion, &belief, at, &visits)?
                .with_detection(state.detection);
            let next = if rng.random::<f64>() < params.exploration {
                let cells: Vec<Cell> = here.successors().collect();
                cells[rng.random_range(0..cells.len())]
            } else {
                match guide {
                    Guide::Infotaxis(policy) => policy.plan(&here, &mut rng)?.steps[0],
                    Guide::Solution(solution, tie, decision) => {
                        solution.decide(&here, *tie, *decision)?.steps[0]
                    }
                }
            };
            let p_end = state.detection * belief.prob(next);
            if rng.random::<f64>() < p_end || step + 1 == params.max_steps {
                break;
            }
            belief.observe_absence(next, state.detection)?;
            let predictive = belief.predictive(model, next)?;
            let z = draw(&predictive, 0, &mut rng);
            belief.update(model, next, z)?;
            at = next;
        }
    }
    Ok(())
}

/// What steps the simulated searches take (but for the exploration's draws).
pub(crate) enum Guide<'a> {
    /// The first round's: space-aware infotaxis.
    Infotaxis(SpaceAwareInfotaxis),
    /// Later rounds': the solution so far, with its tie tolerance and decision rule.
    Solution(&'a Solution, f64, Decision),
}

/// An outcome `>= from` drawn from `p` renormalised to those outcomes.
fn draw(p: &[f64], from: usize, rng: &mut dyn Rng) -> u32 {
    let total: f64 = p[from.min(p.len())..].iter().sum();
    let mut u = rng.random::<f64>() * total;
    for (z, &pz) in p.iter().enumerate().skip(from) {
        if u < pz {
            return z as u32;
        }
        u -= pz;
    }
    (p.len() - 1) as u32
}

pub(crate) fn normalised(belief: &Posterior) -> Vec<f64> {
    let mut b = belief.to_vec();
    let total: f64 = b.iter().sum();
    for v in &mut b {
        *v /= total;
    }
    b
}

/// FNV-1a (64 bits) of the points' robot cells (little-endian `u64`) and beliefs' bits.
pub(crate) fn points_hash(points: &[(usize, Vec<f64>)]) -> u64 {
    fnv1a(points.iter().flat_map(|(x, b)| {
        (*x as u64)
            .to_le_bytes()
            .into_iter()
            .chain(b.iter().flat_map(|v| v.to_bits().to_le_bytes()))
    }))
}

/// FNV-1a (64 bits) of `bytes`.
pub(crate) fn fnv1a(bytes: impl IntoIterator<Item = u8>) -> u64 {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for byte in bytes {
        hash ^= u64::from(byte);
        hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
    }
    hash
}
