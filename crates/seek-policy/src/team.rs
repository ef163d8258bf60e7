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
