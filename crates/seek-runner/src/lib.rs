//! Experiments for source seeking, and the `seek` binary.
//!
//! - [`config`]: TOML configurations (SPEC section 9), validated once into an
//!   [`Experiment`]; `[sweep]` expands into labelled variants; errors name the file, line,
//!   key and value.
//! - [`registry`]: policy kinds by name (`kind = "blmpc"`, ...), one function per kind.
//! - [`run`]: every episode in parallel (rayon), each with its own random streams, appended
//!   to `episodes.jsonl` as it finishes; `--resume` and `--shard K/N`.
//! - [`merge`]: joining shards; [`summary`]: means and 95% confidence intervals;
//!   [`files`]: the run folder and its atomic writes; [`lock`]: one writer per run folder.
//! - [`trace`] and [`plot`]: one episode in full, and trajectories drawn over the field.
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
//! #[derive(serde::Deserialize)]
//! #[serde(deny_unknown_fields)]
//! struct StillParams {}
//!
//! let registry = Registry::empty().with("still", |table| {
//!     seek_runner::registry::build_from(table, |_: StillParams| Ok::<_, String>(Still))
//! });
//! let experiment = parse_experiment(text, "demo.toml", Overrides::default(), &registry)?;
//! assert_eq!(experiment.jobs().len(), 3);
//! assert_eq!(experiment.variants[0].label, "default");
//! # Ok::<(), seek_runner::Error>(())
//! ```

pub mod config;
mod error;
mod experiment;
pub mod files;
pub mod lock;
pub mod merge;
pub mod plot;
mod record;
pub mod registry;
pub mod run;
pub mod summary;
pub mod trace;

pub use config::{Overrides, load_experiment, parse_experiment};
pub use error::{ConfigError, Error, Result};
pub use experiment::{Experiment, Job, Layout, LayoutPolicy, LayoutVariant, NamedPolicy, Variant};
pub use merge::{MergeReport, merge_runs};
pub use record::EpisodeRecord;
pub use registry::Registry;
pub use run::{Progress, RunOptions, RunReport, Shard, run_experiment};
pub use summary::Summary;
pub use trace::{TraceFile, trace_episode};
