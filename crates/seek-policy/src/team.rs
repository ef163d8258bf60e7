//! Teams of robots sharing one belief (SPEC section 14): the rule that lets any single-robot
//! policy decide for a team.

use rand::Rng;

use seek_bayes::Posterior;
use seek_core::VisitCounts;

use crate::{Error, Plan, Policy, Result, SearchState};

/// Plans for a team sharing one belief with a single-robot policy, robot by robot: the
/// default of [`Policy::plan_team`].
///
/// Robots decide in index order. Robot `r` plans on the belief after the search-theory
/// absence update (with the state's `detection`) of every cell the robots before it will step
/// into, as if they will not find the source there, and with those cells added to its visit
/// counts. So the second robot of a greedy policy does not chase the cell the first one has
/// just claimed: the probability that the source is there, given that the first robot will
/// look, is already spent. A policy that plans several steps sees its teammates' whole plans.
/// Plans are then cut to the shortest one's length, so the team measures again together
/// (SPEC section 14's rounds).
///
/// With unknown source parameters the belief over levels (`source_terms`) is left as it is:
/// only the location marginal takes the hypothetical absences.
///
/// # Errors
/// No states, states of different beliefs' grids, or the policy's own error for any robot.
pub fn plan_in_turn<P: Policy + ?Sized>(
    policy: &P,
    states: &[SearchState<'_>],
    rng: &mut dyn Rng,
) -> Result<Vec<Plan>> {
    let Some(lead) = states.first() else {
        return Err(Error::InvalidPlan("a team needs at least one robot".into()));
    };
    if states.len() == 1 {
        return Ok(vec![policy.plan(lead, rng)?]);
    }
    let mut belief: Posterior = lead.posterior.clone();
    let mut visits: VisitCounts = lead.visits.clone();
    let mut plans = Vec::with_capacity(states.len());
    for state in states {
        let own = SearchState {
            posterior: &belief,
            visits: &visits,
            ..*state
        };
        own.check()?;
        let plan = policy.plan(&own, rng)?;
        for &cell in &plan.steps {
            // A cell the belief is certain of cannot be spent (the update is refused as a
            // contradiction): the belief stays, the visit still counts.
            let _ = belief.observe_absence(cell, state.detection);
            visits.visit(cell);
        }
        plans.push(plan);
    }
    cut_to_shortest(&mut plans);
    Ok(plans)
}

/// Cuts every plan to the length of the shortest (at least one step each).
pub fn cut_to_shortest(plans: &mut [Plan]) {
    let shortest = plans.iter().map(|p| p.steps.len()).min().unwrap_or(0);
    for plan in plans {
        plan.steps.truncate(shortest.max(1));
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use rand::SeedableRng;
    use seek_bayes::ObservationModel;
    use seek_core::{Cell, Connectivity, Grid, Motion};
    use seek_field::{PlumeParams, PoissonSensor};

    use super::*;

    /// Steps to the successor of largest posterior, then stays there for `steps - 1` steps.
    #[derive(Debug)]
    struct Greedy {
        steps: usize,
    }

    impl Policy for Greedy {
        fn plan(&self, s: &SearchState<'_>, _: &mut dyn Rng) -> Result<Plan> {
            let best = s
                .successors()
                .max_by(|a, b| s.posterior.prob(*a).total_cmp(&s.posterior.prob(*b)))
                .expect("a successor");
            // Further steps stay in that cell.
            Ok(Plan::new(vec![best; self.steps.max(1)]))
        }
    }

    #[test]
    fn teammates_in_one_cell_take_different_steps_and_plans_share_a_length() {
        let grid = Grid::new(9, 9).unwrap();
        let model = ObservationModel::new(
            grid,
            Arc::new(PlumeParams::default().validate().unwrap()),
            Arc::new(PoissonSensor::new(5.0).unwrap()),
        )
        .unwrap();
        let mut posterior = Posterior::uniform(grid);
        posterior.update(&model, Cell::new(6, 4), 3).unwrap();
        let mut visits = VisitCounts::new(grid);
        visits.visit(Cell::new(4, 4));
        let motion = Motion::new(Connectivity::Four, true);
        let lead = SearchState::new(&model, motion, &posterior, Cell::new(4, 4), &visits).unwrap();
        let states = [lead, lead, lead];
        let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
        let alone = Greedy { steps: 1 }.plan(&lead, &mut rng).unwrap();
        let team = plan_in_turn(&Greedy { steps: 1 }, &states, &mut rng).unwrap();
        // The first robot decides as one robot would; the others do not follow it.
        assert_eq!(team[0], alone);
        let firsts: std::collections::BTreeSet<Cell> = team.iter().map(|p| p.steps[0]).collect();
        assert_eq!(firsts.len(), 3, "{team:?}");
        // Without the rule, every robot takes the first one's step.
        assert!(
            states
                .iter()
                .all(|s| Greedy { steps: 1 }.plan(s, &mut rng).unwrap() == alone)
        );
        // Plans of different lengths are cut to the shortest.
        struct Mixed;
        impl std::fmt::Debug for Mixed {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("Mixed")
            }
        }
        impl Policy for Mixed {
            fn plan(&self, s: &SearchState<'_>, rng: &mut dyn Rng) -> Result<Plan> {
                let steps = 1 + s.visits.total() as usize % 3;
                Greedy { steps }.plan(s, rng)
            }
        }
        let mixed = plan_in_turn(&Mixed, &states, &mut rng).unwrap();
        let lengths: Vec<usize> = mixed.iter().map(|p| p.steps.len()).collect();
        assert!(lengths.iter().all(|&l| l == lengths[0]), "{lengths:?}");
        assert!(plan_in_turn(&Mixed, &[], &mut rng).is_err());
    }
}
