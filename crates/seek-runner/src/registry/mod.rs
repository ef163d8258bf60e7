//! The extension points by name: field models, sensor models, BLMPC reward terms and policy
//! kinds (SPEC section 11).
//!
//! A configuration names what it runs: `[scenario.field] model = "plume"`,
//! `[scenario.sensor] model = "poisson"`, `[policies.NAME] kind = "blmpc"` and, in a BLMPC
//! table, `terms = [{ term = "detection" }, ...]`. Each name is looked up in one [`Kinds`]
//! of a [`Registry`]; its entry deserialises the rest of the table into its parameter type
//! (`deny_unknown_fields`), validates it once and builds the object. [`Registry::standard`]
//! registers the workspace's own models and policies through the same public methods an
//! outside crate uses ([`Registry::with_field`], [`Registry::with_sensor`],
//! [`Registry::with_term`], [`Registry::with_policy`]), so an embedding crate adds its own
//! without editing this one and runs the whole `seek` command line with them
//! ([`cli::main`](crate::cli::main)).
//!
//! # Example
//! ```
//! use seek_core::ParamError;
//! use seek_policy::{Plan, Policy, SearchState};
//! use seek_runner::Registry;
//!
//! /// Never moves.
//! #[derive(Debug)]
//! struct Still;
//! impl Policy for Still {
//!     fn plan(&self, s: &SearchState<'_>, _: &mut dyn rand::Rng) -> seek_policy::Result<Plan> {
//!         Ok(Plan::new(vec![s.robot]))
//!     }
//! }
//!
//! #[derive(serde::Serialize, serde::Deserialize)]
//! #[serde(deny_unknown_fields)]
//! struct StillParams {}
//!
//! let registry = Registry::standard().with_policy(
//!     "still",
//!     "stays where it is",
//!     |_: StillParams, _: &Registry| Ok(Box::new(Still) as Box<dyn Policy>),
//! );
//! assert!(registry.policies.contains("still") && registry.policies.contains("blmpc"));
//! assert_eq!(registry.fields.default_name(), Some("plume"));
//! # let _ = ParamError::new("k", 1, "must be");
//! ```

mod kinds;
mod standard;
mod worlds;

use serde::Serialize;
use serde::de::DeserializeOwned;

use seek_core::ParamError;
use seek_field::{Field, Sensor};
use seek_plan::{BlmpcParams, RewardTerm};
use seek_policy::Policy;
use seek_sim::World;

pub use kinds::{Built, Kinds, Seg, TableError, from_table, type_name};
pub(crate) use worlds::build_sensor;
pub use worlds::{WorldContext, decode_movie, encode_movie, read_movie};

/// The four registries a configuration's names are looked up in.
#[derive(Debug, Clone)]
pub struct Registry {
    /// `[scenario.field] model = NAME`.
    pub fields: Kinds<dyn Field>,
    /// `[scenario.sensor] model = NAME`.
    pub sensors: Kinds<dyn Sensor>,
    /// BLMPC's `terms = [{ term = NAME, ... }]`; a term is given the policy's parameters.
    pub terms: Kinds<dyn RewardTerm, BlmpcParams>,
    /// `[policies.X] kind = NAME`; a policy is given the whole registry (BLMPC looks up its
    /// terms there).
    pub policies: Kinds<dyn Policy, Registry>,
    /// `[scenario.world] kind = NAME` (SPEC section 12); a world is given the robot's model
    /// as resolved and the configuration's folder.
    pub worlds: Kinds<dyn World, WorldContext>,
}

impl Registry {
    /// No entries at all.
    #[must_use]
    pub fn empty() -> Self {
        Self {
            fields: Kinds::new("field model", "model"),
            sensors: Kinds::new("sensor model", "model"),
            terms: Kinds::new("reward term", "term"),
            policies: Kinds::new("policy kind", "kind"),
            worlds: Kinds::new("world kind", "kind"),
        }
    }

    /// The workspace's own: fields `plume` (the default) and `exponential`; sensors
    /// `poisson` (the default), `binary` and `truncated`; terms `detection`, `terminal` and
    /// `information`; policies `blmpc` (SPEC section 5) and the baselines of section 6,
    /// `expected-rate`, `infotaxis`, `entrotaxis`, `space-aware-infotaxis`, `thompson`,
    /// `random-walk`, `tree-search`, `perseus`; worlds `model` (the default), `puff` and `replay`
    /// (SPEC section 12).
    #[must_use]
    pub fn standard() -> Self {
        standard::register(Self::empty())
    }

    /// With a field model: `[scenario.field] model = "name"` deserialises into `P`, which
    /// `build` validates into the field.
    #[must_use]
    pub fn with_field<P: DeserializeOwned + Serialize>(
        mut self,
        name: &str,
        description: &str,
        build: impl Fn(P) -> Result<Box<dyn Field>, ParamError> + Send + Sync + 'static,
    ) -> Self {
        self.fields
            .register(name, description, move |p: P, _: &()| build(p));
        self
    }

    /// With a sensor model, as [`Registry::with_field`].
    #[must_use]
    pub fn with_sensor<P: DeserializeOwned + Serialize>(
        mut self,
        name: &str,
        description: &str,
        build: impl Fn(P) -> Result<Box<dyn Sensor>, ParamError> + Send + Sync + 'static,
    ) -> Self {
        self.sensors
            .register(name, description, move |p: P, _: &()| build(p));
        self
    }

    /// With a BLMPC reward term: `{ term = "name", ... }` deserialises into `P`, which
    /// `build` validates into the term, given the policy's parameters.
    #[must_use]
    pub fn with_term<P: DeserializeOwned + Serialize>(
        mut self,
        name: &str,
        description: &str,
        build: impl Fn(P, &BlmpcParams) -> Result<Box<dyn RewardTerm>, ParamError>
        + Send
        + Sync
        + 'static,
    ) -> Self {
        self.terms.register(name, description, build);
        self
    }

    /// With a policy kind: `[policies.X] kind = "name"` deserialises into `P` (without
    /// `kind`), which `build` validates into the policy, given this registry.
    #[must_use]
    pub fn with_policy<P: DeserializeOwned + Serialize>(
        mut self,
        name: &str,
        description: &str,
        build: impl Fn(P, &Registry) -> Result<Box<dyn Policy>, ParamError> + Send + Sync + 'static,
    ) -> Self {
        self.policies.register(name, description, build);
        self
    }

    /// With a world kind: `[scenario.world] kind = "name"` deserialises into `P` (without
    /// `kind`), which `build` validates into the world, given the robot's model and the
    /// configuration's folder.
    #[must_use]
    pub fn with_world<P: DeserializeOwned + Serialize>(
        mut self,
        name: &str,
        description: &str,
        build: impl Fn(P, &WorldContext) -> Result<Box<dyn World>, ParamError> + Send + Sync + 'static,
    ) -> Self {
        self.worlds.register(name, description, build);
        self
    }

    /// Every registry's entries, one line each, for `seek check --list`.
    #[must_use]
    pub fn describe(&self) -> String {
        let mut out = String::new();
        let mut section = |title: &str, entries: Vec<(&str, &str)>, default: Option<&str>| {
            out.push_str(title);
            out.push('\n');
            for (name, description) in entries {
                let mark = if default == Some(name) {
                    " (default)"
                } else {
                    ""
                };
                out.push_str(&format!("  {name}{mark}: {description}\n"));
            }
        };
        section(
            "field models ([scenario.field] model = ...):",
            self.fields.entries().collect(),
            self.fields.default_name(),
        );
        section(
            "sensor models ([scenario.sensor] model = ...):",
            self.sensors.entries().collect(),
            self.sensors.default_name(),
        );
        section(
            "policy kinds ([policies.NAME] kind = ...):",
            self.policies.entries().collect(),
            None,
        );
        section(
            "BLMPC reward terms (terms = [{ term = ... }]):",
            self.terms.entries().collect(),
            None,
        );
        section(
            "worlds ([scenario.world] kind = ...):",
            self.worlds.entries().collect(),
            self.worlds.default_name(),
        );
        out
    }
}

impl Default for Registry {
    fn default() -> Self {
        Self::standard()
    }
}
