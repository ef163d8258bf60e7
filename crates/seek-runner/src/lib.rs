//! Experiments for source seeking, and the `seek` binary.
//!
//! - [`config`]: TOML configurations (SPEC section 9), validated once into an
//!   [`Experiment`]; `[sweep]` expands into labelled variants; errors name the file, line,
//!   key and value.
//! - [`registry`]: field models, sensor models, BLMPC reward terms and policy kinds by
//!   name (`model = "plume"`, `kind = "blmpc"`, ...), the workspace's registered like
//!   anyone's; [`cli`]: the whole `seek` command line over a registry, for the `seek`
//!   binary and for crates that add their own entries.
//! - [`run`]: every episode in parallel (rayon), each with its own random streams, appended
//!   to `episodes.jsonl` as it finishes; `--resume` and `--shard K/N`.
//! - [`merge`]: joining shards; [`summary`]: means and 95% confidence intervals;
//!   [`files`]: the run folder and its atomic writes; [`lock`]: one writer per run folder.
//! - [`trace`] and [`plot`]: one episode in full, and trajectories drawn over the field.
//! - [`timeline`], [`animate`] and [`view`]: a traced search as it unfolds, as a GIF and as
//!   one self-contained HTML viewer.
//!
//! # Where it sits
//! Below: every other crate of `seek`: the policies of [`seek-plan`](seek_plan) and
//! [`seek-baselines`](seek_baselines), the simulator [`seek-sim`](seek_sim),
//! [`seek-policy`](seek_policy), [`seek-bayes`](seek_bayes), [`seek-field`](seek_field) and
//! [`seek-core`](seek_core). Above: nothing of `seek`; your own binary, if you register policy
//! kinds of your own and run the same command line.
//!
//! No optional Cargo features.
//!
//! # Example
//! ```
//! use seek_runner::{Overrides, Registry, parse_experiment};
//!
//! let text = r#"
//! name = "demo"
//! episodes = 3
//! seed = 7
//! [scenario]
//! grid = [9, 9]
//! [policies.still]
//! kind = "still"
//! "#;
//! # #[derive(Debug)] struct Still;
//! # impl seek_policy::Policy for Still {
//! #     fn plan(&self, s: &seek_policy::SearchState<'_>, _: &mut dyn rand::Rng)
//! #         -> seek_policy::Result<seek_policy::Plan> { Ok(seek_policy::Plan::new(vec![s.robot])) }
//! # }
//! /// A policy kind of your own: its parameters (none here) and their validation.
//! #[derive(serde::Serialize, serde::Deserialize)]
//! #[serde(deny_unknown_fields)]
//! struct StillParams {}
//!
//! let registry = Registry::standard().with_policy("still", "stays put", |_: StillParams, _: &Registry| {
//!     Ok(Box::new(Still) as Box<dyn seek_policy::Policy>)
//! });
//! let experiment = parse_experiment(text, "demo.toml", Overrides::default(), &registry)?;
//! assert_eq!(experiment.jobs().len(), 3);
//! assert_eq!(experiment.variants[0].label, "default");
//! # Ok::<(), seek_runner::Error>(())
//! ```

pub mod animate;
pub mod cli;
pub mod config;
mod error;
mod experiment;
pub mod files;
pub mod fit;
pub mod lock;
pub mod merge;
pub mod movie;
pub mod plot;
mod record;
pub mod registry;
pub mod run;
pub mod summary;
pub mod timeline;
pub mod trace;
pub mod view;

pub use config::{ModelSpec, Overrides, load_experiment, parse_experiment};
pub use error::{ConfigError, Error, Result};
pub use experiment::{Experiment, Job, Layout, LayoutPolicy, LayoutVariant, NamedPolicy, Variant};
pub use merge::{MergeReport, merge_runs};
pub use record::EpisodeRecord;
pub use registry::Registry;
pub use run::{Progress, RunOptions, RunReport, Shard, run_experiment};
pub use summary::Summary;
pub use trace::{TRACE_FORMAT, TraceFile, load_trace, trace_episode, trace_episode_with_frames};

// The README's example runs with the doc tests, so the registry page cannot drift.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
