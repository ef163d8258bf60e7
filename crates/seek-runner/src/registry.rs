//! Policy kinds by name: `[policies.NAME] kind = "..."` to a boxed [`Policy`].
//!
//! A kind maps to one function that deserialises the policy's table (without `kind`) into
//! the kind's parameters (`deny_unknown_fields`), validates them once and boxes the policy.
//! [`Registry::standard`] holds the workspace's policies; [`Registry::with`] adds one of
//! yours, so a new policy runs from a configuration without editing this crate.

use std::fmt::Display;

use serde::de::DeserializeOwned;

use seek_policy::Policy;

/// Why a policy table was refused: the key inside the table (when known) and the reason.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PolicyProblem {
    /// The key inside `[policies.NAME]` (`alpha`), if the error names one.
    pub key: Option<String>,
    /// What is wrong.
    pub message: String,
}

/// Builds a policy from its table (without `kind`).
pub type BuildPolicy = fn(toml::Table) -> Result<Box<dyn Policy>, PolicyProblem>;

/// The known policy kinds.
#[derive(Debug, Clone)]
pub struct Registry {
    kinds: Vec<(&'static str, BuildPolicy)>,
}

impl Registry {
    /// No kinds at all.
    #[must_use]
    pub fn empty() -> Self {
        Self { kinds: Vec::new() }
    }

    /// The workspace's policies: `blmpc` (SPEC section 5) and the baselines of section 6,
    /// `expected-rate`, `infotaxis`, `entrotaxis`, `space-aware-infotaxis`, `thompson` and
    /// `random-walk`.
    #[must_use]
    pub fn standard() -> Self {
        use seek_baselines::{
            EntrotaxisParams, ExpectedRateParams, InfotaxisParams, RandomWalkParams,
            SpaceAwareInfotaxisParams, ThompsonParams,
        };
        Self::empty()
            .with("blmpc", |t| build_from(t, seek_plan::BlmpcParams::validate))
            .with("expected-rate", |t| {
                build_from(t, ExpectedRateParams::validate)
            })
            .with("infotaxis", |t| build_from(t, InfotaxisParams::validate))
            .with("entrotaxis", |t| build_from(t, EntrotaxisParams::validate))
            .with("space-aware-infotaxis", |t| {
                build_from(t, SpaceAwareInfotaxisParams::validate)
            })
            .with("thompson", |t| build_from(t, ThompsonParams::validate))
            .with("random-walk", |t| build_from(t, RandomWalkParams::validate))
            .with("tree-search", |t| {
                build_from(t, seek_baselines::TreeSearchParams::validate)
            })
    }

    /// With one more kind (replacing a kind of the same name).
    #[must_use]
    pub fn with(mut self, kind: &'static str, build: BuildPolicy) -> Self {
        self.kinds.retain(|(k, _)| *k != kind);
        self.kinds.push((kind, build));
        self
    }

    /// The kind names, in registration order.
    pub fn kinds(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.kinds.iter().map(|(k, _)| *k)
    }

    /// Builds a policy of `kind` from `params`.
    ///
    /// # Errors
    /// An unknown kind, or the kind's parameter errors.
    pub fn build(&self, kind: &str, params: toml::Table) -> Result<Box<dyn Policy>, PolicyProblem> {
        match self.kinds.iter().find(|(k, _)| *k == kind) {
            Some((_, build)) => build(params),
            None => Err(PolicyProblem {
                key: Some("kind".into()),
                message: format!(
                    "unknown policy kind; known kinds: {}",
                    self.kinds().collect::<Vec<_>>().join(", ")
                ),
            }),
        }
    }
}

impl Default for Registry {
    fn default() -> Self {
        Self::standard()
    }
}

/// The key an `unknown field` message of serde names.
pub(crate) fn unknown_field(message: &str) -> Option<&str> {
    let rest = message.strip_prefix("unknown field `")?;
    rest.split('`').next()
}

/// The keys and indices of a deserialisation error's path, outermost first.
pub(crate) fn path_keys(path: &serde_path_to_error::Path) -> Vec<String> {
    path.iter()
        .filter_map(|s| match s {
            serde_path_to_error::Segment::Map { key } => Some(key.clone()),
            serde_path_to_error::Segment::Seq { index } => Some(index.to_string()),
            _ => None,
        })
        .collect()
}

/// Deserialises `params` into `P` (errors name the key) and validates it into a policy;
/// a validation error whose message starts with a key of the table names that key.
///
/// # Errors
/// Unknown keys, wrong types and `validate`'s errors.
pub fn build_from<P, T, E>(
    params: toml::Table,
    validate: impl FnOnce(P) -> Result<T, E>,
) -> Result<Box<dyn Policy>, PolicyProblem>
where
    P: DeserializeOwned,
    T: Policy + 'static,
    E: Display,
{
    let value = toml::Value::Table(params.clone());
    let parsed: P = serde_path_to_error::deserialize(value).map_err(|e| {
        let message = e.inner().message().to_owned();
        let mut key = path_keys(e.path());
        if let Some(field) = unknown_field(&message) {
            if key.last().map(String::as_str) != Some(field) {
                key.push(field.to_owned());
            }
        }
        PolicyProblem {
            key: (!key.is_empty()).then(|| key.join(".")),
            message,
        }
    })?;
    validate(parsed)
        .map(|p| Box::new(p) as Box<dyn Policy>)
        .map_err(|e| {
            let message = e.to_string();
            let first = message.split([' ', '[']).next().unwrap_or_default();
            let key = params.contains_key(first).then(|| first.to_owned());
            let message = match &key {
                Some(k) => message
                    .strip_prefix(k.as_str())
                    .map_or(message.clone(), |m| m.trim_start().to_owned()),
                None => message,
            };
            PolicyProblem { key, message }
        })
}

#[cfg(test)]
mod tests {
    use rand::Rng;
    use serde::Deserialize;

    use seek_policy::{Plan, Result, SearchState};

    use super::*;

    #[derive(Debug)]
    struct Still;

    impl Policy for Still {
        fn plan(&self, s: &SearchState<'_>, _: &mut dyn Rng) -> Result<Plan> {
            Ok(Plan::new(vec![s.robot]))
        }
    }

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct StillParams {
        #[serde(default)]
        alpha: f64,
    }

    fn validate(p: StillParams) -> std::result::Result<Still, String> {
        if (0.0..=1.0).contains(&p.alpha) {
            Ok(Still)
        } else {
            Err(format!("alpha must be in [0, 1], got {}", p.alpha))
        }
    }

    fn registry() -> Registry {
        Registry::empty().with("still", |t| build_from(t, validate))
    }

    fn table(text: &str) -> toml::Table {
        toml::from_str(text).unwrap()
    }

    #[test]
    fn builds_known_kinds_and_names_bad_keys() {
        let r = registry();
        assert!(r.build("still", table("alpha = 0.5")).is_ok());
        let e = r.build("still", table("alpha = 2.0")).err().unwrap();
        assert_eq!(e.key.as_deref(), Some("alpha"));
        assert_eq!(e.message, "must be in [0, 1], got 2");
        let e = r.build("still", table("alpha = \"x\"")).err().unwrap();
        assert_eq!(e.key.as_deref(), Some("alpha"));
        assert!(e.message.contains("invalid type"), "{}", e.message);
        let e = r.build("still", table("beta = 1")).err().unwrap();
        assert_eq!(e.key.as_deref(), Some("beta"));
        let e = r.build("walk", table("")).err().unwrap();
        assert_eq!(e.key.as_deref(), Some("kind"));
        assert!(e.message.contains("known kinds: still"), "{}", e.message);
    }
}
