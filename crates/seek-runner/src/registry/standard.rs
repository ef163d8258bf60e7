//! The workspace's own entries, registered through the same public methods as anyone's.

use std::sync::Arc;

use toml::{Table, Value};

use seek_baselines::{
    EntrotaxisParams, ExpectedRateParams, InfotaxisParams, RandomWalkParams,
    SpaceAwareInfotaxisParams, ThompsonParams,
};
use seek_field::{BinaryParams, ExponentialParams, PlumeParams, PoissonParams, TruncatedParams};
use seek_plan::{
    BlmpcParams, DetectionTermParams, InformationTermParams, RewardTerm, TerminalTermParams,
};
use seek_policy::Policy;

use super::{Built, Registry, Seg, TableError, from_table, type_name};

/// `registry` with every built-in field, sensor, reward term and policy.
pub(super) fn register(registry: Registry) -> Registry {
    let mut registry = registry
        .with_field(
            "plume",
            "turbulent plume of eq. (16), with wind",
            |p: PlumeParams| Ok(Box::new(p.validate()?)),
        )
        .with_field(
            "exponential",
            "Rs exp(-|x - theta| / length) (section II)",
            |p: ExponentialParams| Ok(Box::new(p.validate()?)),
        )
        .with_sensor(
            "poisson",
            "counts z ~ Poisson(R dt), eq. (6)",
            |p: PoissonParams| Ok(Box::new(p.validate()?)),
        )
        .with_sensor(
            "binary",
            "1 if the Poisson count is at least one, else 0",
            |p: BinaryParams| Ok(Box::new(p.validate()?)),
        )
        .with_sensor(
            "truncated",
            "counts 0..K-1, the last meaning K-1 or more (OTTO's hits)",
            |p: TruncatedParams| Ok(Box::new(p.validate()?)),
        )
        .with_term(
            "detection",
            "pi_k(x) beta(x, m), the geometric beta of the policy's alpha (eq. 2)",
            |p: DetectionTermParams, policy: &BlmpcParams| Ok(Box::new(p.validate(policy)?)),
        )
        .with_term(
            "terminal",
            "lambda T(x_I), the expected rate at the window's end (problem 11)",
            |p: TerminalTermParams, _: &BlmpcParams| Ok(Box::new(p.validate()?)),
        )
        .with_term(
            "information",
            "weight H(pi_k) for the closing measurement (problem 5)",
            |p: InformationTermParams, _: &BlmpcParams| Ok(Box::new(p.validate()?)),
        );
    super::worlds::register(&mut registry.worlds);
    registry.fields.set_default("plume");
    registry.sensors.set_default("poisson");
    registry.policies.register_table(
        "blmpc",
        "Bayesian learning MPC, Algorithm 1 (terms default to detection + terminal)",
        blmpc,
    );
    registry
        .with_policy(
            "expected-rate",
            "step to the largest expected rate T(x')",
            |p: ExpectedRateParams, _: &Registry| Ok(Box::new(p.validate()?) as Box<dyn Policy>),
        )
        .with_policy(
            "infotaxis",
            "least expected entropy after the step (Vergassola et al. 2007)",
            |p: InfotaxisParams, _: &Registry| Ok(Box::new(p.validate()?) as Box<dyn Policy>),
        )
        .with_policy(
            "entrotaxis",
            "largest entropy of the predicted measurement (Hutchinson et al. 2018)",
            |p: EntrotaxisParams, _: &Registry| Ok(Box::new(p.validate()?) as Box<dyn Policy>),
        )
        .with_policy(
            "space-aware-infotaxis",
            "distance and entropy combined (Loisy & Eloy 2022)",
            |p: SpaceAwareInfotaxisParams, _: &Registry| {
                Ok(Box::new(p.validate()?) as Box<dyn Policy>)
            },
        )
        .with_policy(
            "thompson",
            "a shortest-path step to a source drawn from the belief",
            |p: ThompsonParams, _: &Registry| Ok(Box::new(p.validate()?) as Box<dyn Policy>),
        )
        .with_policy(
            "random-walk",
            "a uniformly drawn step",
            |p: RandomWalkParams, _: &Registry| Ok(Box::new(p.validate()?) as Box<dyn Policy>),
        )
        .with_policy(
            "perseus",
            "point-based value iteration on simulated beliefs, one step ahead (Spaan & Vlassis 2005)",
            |p: seek_baselines::PerseusParams, _: &Registry| {
                Ok(Box::new(p.validate()?) as Box<dyn Policy>)
            },
        )
        .with_policy(
            "tree-search",
            "expectimax over moves and hit outcomes with space-aware infotaxis at the leaves",
            |p: seek_baselines::TreeSearchParams, _: &Registry| {
                Ok(Box::new(p.validate()?) as Box<dyn Policy>)
            },
        )
}

/// `kind = "blmpc"`: [`BlmpcParams`], and the objective's terms from `terms` when given
/// (each looked up in the registry's terms), else the paper's two.
fn blmpc(table: &Table, registry: &Registry) -> Result<Built<dyn Policy>, TableError> {
    let mut rest = table.clone();
    let terms = rest.remove("terms");
    let params: BlmpcParams = from_table(&rest)?;
    let mut policy = params.clone().validate()?;
    if let Some(terms) = terms {
        if table.contains_key("lambda") {
            return Err(TableError::at(
                "terms",
                "cannot be given with lambda: put lambda in the terminal term ({ term = \"terminal\", lambda = ... })",
            ));
        }
        policy = policy.with_terms(build_terms(&terms, registry, &params)?);
    }
    Ok(Built {
        value: Box::new(policy),
        params: table.clone(),
    })
}

/// The terms of a `terms` list, in order.
fn build_terms(
    terms: &Value,
    registry: &Registry,
    params: &BlmpcParams,
) -> Result<Vec<Arc<dyn RewardTerm>>, TableError> {
    let shape = "must be a list of tables such as { term = \"detection\" }";
    let Some(list) = terms.as_array() else {
        return Err(TableError::at(
            "terms",
            format!("{shape}, not a {}", type_name(terms)),
        ));
    };
    if list.is_empty() {
        return Err(TableError::at("terms", format!("{shape}; it is empty")));
    }
    let mut out = Vec::with_capacity(list.len());
    for (i, item) in list.iter().enumerate() {
        let at = [Seg::Key("terms".into()), Seg::Index(i)];
        let Some(table) = item.as_table() else {
            return Err(TableError {
                path: Vec::new(),
                message: format!("{shape}, not a {}", type_name(item)),
            }
            .within(at));
        };
        let (_, built) = registry
            .terms
            .build_tagged(table, params)
            .map_err(|e| e.within(at.clone()))?;
        out.push(Arc::from(built.value));
    }
    Ok(out)
}
