//! A validated experiment: its variants (sweep points), their policies and its episodes.

use serde::{Deserialize, Serialize};

use seek_policy::Policy;
use seek_sim::{EpisodeSeeds, Scenario};

use crate::config::scenario::ScenarioParams;

/// A policy with its name in the configuration (`[policies.NAME]`).
#[derive(Debug)]
pub struct NamedPolicy {
    /// The name: the `policy` of every output.
    pub name: String,
    /// Its `kind`.
    pub kind: String,
    /// Its table without `kind`, as written.
    pub params: toml::Table,
    /// The validated policy.
    pub policy: Box<dyn Policy>,
}

/// One point of the sweep (or the only scenario of an experiment without one).
#[derive(Debug)]
pub struct Variant {
    /// The label: the `scenario` of every output, and part of every episode's seed.
    pub label: String,
    /// Episodes per policy.
    pub episodes: u64,
    /// The scenario as configured.
    pub params: ScenarioParams,
    /// The validated scenario.
    pub scenario: Scenario,
    /// Its policies, in the configuration's order.
    pub policies: Vec<NamedPolicy>,
}

/// One episode to run: indices into the experiment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Job {
    /// Index of the variant.
    pub variant: usize,
    /// Index of the policy within the variant.
    pub policy: usize,
    /// Episode index.
    pub episode: u64,
}

/// The shape of an experiment: its variants' labels and episode counts and their policies'
/// names. It is all that ordering, checking and summarising results needs, and it reads
/// back from the `experiment.json` of a run folder (so `seek merge` needs no configuration).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Layout {
    /// The experiment's name.
    pub name: String,
    /// Its master seed.
    pub seed: u64,
    /// Its variants, in sweep order.
    pub variants: Vec<LayoutVariant>,
}

/// One variant of a [`Layout`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct LayoutVariant {
    /// Its label.
    pub label: String,
    /// Episodes per policy.
    pub episodes: u64,
    /// Its policies, in order.
    pub policies: Vec<LayoutPolicy>,
}

/// One policy of a [`LayoutVariant`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct LayoutPolicy {
    /// Its name.
    pub name: String,
}

impl Layout {
    /// Reads the layout of a resolved configuration ([`Experiment::resolved`]).
    ///
    /// # Errors
    /// A value that is not a resolved configuration.
    pub fn from_resolved(resolved: &serde_json::Value) -> serde_json::Result<Self> {
        Self::deserialize(resolved)
    }

    /// Every episode in canonical order: variants in sweep order, policies in the
    /// configuration's order, episodes ascending.
    #[must_use]
    pub fn jobs(&self) -> Vec<Job> {
        let mut jobs = Vec::new();
        for (v, variant) in self.variants.iter().enumerate() {
            for p in 0..variant.policies.len() {
                jobs.extend((0..variant.episodes).map(|episode| Job {
                    variant: v,
                    policy: p,
                    episode,
                }));
            }
        }
        jobs
    }

    /// The job of (scenario label, policy name, episode), if the experiment has it.
    #[must_use]
    pub fn find_job(&self, scenario: &str, policy: &str, episode: u64) -> Option<Job> {
        let v = self.variants.iter().position(|v| v.label == scenario)?;
        let p = self.variants[v]
            .policies
            .iter()
            .position(|p| p.name == policy)?;
        (episode < self.variants[v].episodes).then_some(Job {
            variant: v,
            policy: p,
            episode,
        })
    }

    /// The (scenario label, policy name) of a job.
    #[must_use]
    pub fn names(&self, job: Job) -> (&str, &str) {
        let v = &self.variants[job.variant];
        (&v.label, &v.policies[job.policy].name)
    }
}

/// A validated experiment, ready to run.
#[derive(Debug)]
pub struct Experiment {
    /// The output folder's name.
    pub name: String,
    /// The master seed.
    pub seed: u64,
    /// The variants, in sweep order.
    pub variants: Vec<Variant>,
}

#[derive(Serialize)]
struct ResolvedPolicy<'a> {
    name: &'a str,
    kind: &'a str,
    params: &'a toml::Table,
}

#[derive(Serialize)]
struct ResolvedVariant<'a> {
    label: &'a str,
    episodes: u64,
    scenario: &'a ScenarioParams,
    policies: Vec<ResolvedPolicy<'a>>,
}

#[derive(Serialize)]
struct Resolved<'a> {
    name: &'a str,
    seed: u64,
    variants: Vec<ResolvedVariant<'a>>,
}

impl Experiment {
    pub(crate) fn new(name: String, seed: u64, variants: Vec<Variant>) -> Self {
        Self {
            name,
            seed,
            variants,
        }
    }

    /// The experiment's [`Layout`].
    #[must_use]
    pub fn layout(&self) -> Layout {
        Layout {
            name: self.name.clone(),
            seed: self.seed,
            variants: self
                .variants
                .iter()
                .map(|v| LayoutVariant {
                    label: v.label.clone(),
                    episodes: v.episodes,
                    policies: v
                        .policies
                        .iter()
                        .map(|p| LayoutPolicy {
                            name: p.name.clone(),
                        })
                        .collect(),
                })
                .collect(),
        }
    }

    /// Every episode in canonical order (see [`Layout::jobs`]).
    #[must_use]
    pub fn jobs(&self) -> Vec<Job> {
        self.layout().jobs()
    }

    /// The random streams of a job: `EpisodeSeeds::derive(seed, label, policy, episode)`.
    #[must_use]
    pub fn seeds(&self, job: Job) -> EpisodeSeeds {
        let variant = &self.variants[job.variant];
        EpisodeSeeds::derive(
            self.seed,
            &variant.label,
            &variant.policies[job.policy].name,
            job.episode,
        )
    }

    /// The resolved configuration (every variant with its scenario and policy parameters),
    /// stored beside the results so that resuming and merging can check they belong to the
    /// same experiment.
    #[must_use]
    pub fn resolved(&self) -> serde_json::Value {
        let resolved = Resolved {
            name: &self.name,
            seed: self.seed,
            variants: self
                .variants
                .iter()
                .map(|v| ResolvedVariant {
                    label: &v.label,
                    episodes: v.episodes,
                    scenario: &v.params,
                    policies: v
                        .policies
                        .iter()
                        .map(|p| ResolvedPolicy {
                            name: &p.name,
                            kind: &p.kind,
                            params: &p.params,
                        })
                        .collect(),
                })
                .collect(),
        };
        serde_json::to_value(resolved).expect("the resolved configuration is plain data")
    }
}
