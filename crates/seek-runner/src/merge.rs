//! `seek merge`: joining the shards of a run (or any parts of it) into one result.
//!
//! The inputs are run folders (`DIR/<name>/`, whose `shards/*/` are taken, and its own
//! `episodes.jsonl` if it has one) or shard folders (`DIR/<name>/shards/K-of-N/`), in any
//! mix. All must hold the same resolved configuration (`experiment.json`). Their episodes
//! are joined: an episode found twice must be the same episode (every field but `wall_us`)
//! and is kept once; an episode the experiment does not have is an error; and unless
//! `partial` is set, every episode of the experiment must be there. Because an episode's
//! result does not depend on how the work was split, shards of different splits may be
//! mixed. The output is the run folder layout of `seek run`, canonically ordered.

use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::experiment::Layout;
use crate::files::{self, EPISODES, EXPERIMENT};
use crate::record::EpisodeRecord;
use crate::run::check_records;
use crate::summary::Summary;
use crate::{Error, Result};

/// What a merge did.
#[derive(Debug, Clone, PartialEq)]
pub struct MergeReport {
    /// The folder written.
    pub dir: PathBuf,
    /// The folders read.
    pub inputs: Vec<PathBuf>,
    /// Episodes in the result.
    pub episodes: usize,
    /// Episodes of the experiment that no input had (0 unless `partial`).
    pub missing: usize,
    /// The summary written.
    pub summary: Summary,
}

/// The folders `input` stands for: its shards and itself if it holds episodes.
fn expand_input(input: &Path) -> Result<Vec<PathBuf>> {
    let shards = input.join("shards");
    let mut out = Vec::new();
    if input.join(EPISODES).is_file() {
        out.push(input.to_owned());
    }
    if shards.is_dir() {
        let mut found: Vec<PathBuf> = std::fs::read_dir(&shards)
            .map_err(|e| Error::io(&shards, e))?
            .filter_map(|entry| entry.ok().map(|e| e.path()))
            .filter(|p| p.join(EXPERIMENT).is_file())
            .collect();
        found.sort();
        out.extend(found);
    }
    if out.is_empty() {
        return Err(Error::Usage(format!(
            "{} is neither a run folder nor a shard folder (no {EPISODES}, no shards/)",
            input.display()
        )));
    }
    Ok(out)
}

/// Merges the results in `inputs` into `out/<name>/` (by default the first input if it is a
/// run folder with shards, else `results/<name>/`).
///
/// # Errors
/// Inputs of different experiments, conflicting or foreign episodes, missing episodes
/// (unless `partial`), I/O errors.
pub fn merge_runs(inputs: &[PathBuf], out: Option<&Path>, partial: bool) -> Result<MergeReport> {
    let Some(first_input) = inputs.first() else {
        return Err(Error::Usage("merge needs at least one folder".into()));
    };
    let mut folders = Vec::new();
    for input in inputs {
        for f in expand_input(input)? {
            if !folders.contains(&f) {
                folders.push(f);
            }
        }
    }
    let mut resolved: Option<(PathBuf, Value)> = None;
    for f in &folders {
        let Some(stored) = files::read_experiment(f)? else {
            return Err(Error::Usage(format!(
                "{} has no {EXPERIMENT}: not the output of seek run",
                f.display()
            )));
        };
        match &resolved {
            None => resolved = Some((f.clone(), stored)),
            Some((_, first)) => files::check_same_experiment(f, &stored, first)?,
        }
    }
    let (_, resolved) = resolved.expect("at least one folder");
    let layout = Layout::from_resolved(&resolved).map_err(|source| Error::Json {
        path: folders[0].join(EXPERIMENT),
        source,
    })?;
    let mut joined: Vec<EpisodeRecord> = Vec::new();
    for f in &folders {
        joined.extend(files::read_episodes(&f.join(EPISODES), false)?);
    }
    let label = if folders.len() == 1 {
        folders[0].join(EPISODES)
    } else {
        PathBuf::from(format!("the {} inputs", folders.len()))
    };
    let done = check_records(&label, &layout, &|_| true, joined)?;
    let all = layout.jobs();
    let missing: Vec<_> = all.iter().filter(|j| !done.contains_key(j)).collect();
    if !missing.is_empty() && !partial {
        let (scenario, policy) = layout.names(*missing[0]);
        return Err(Error::Mismatch(format!(
            "{} of {} episodes are missing (the first: episode {} of policy {policy} in scenario {scenario}); run the missing shards, or pass --partial",
            missing.len(),
            all.len(),
            missing[0].episode
        )));
    }
    let dir = match out {
        Some(o) => o.join(&layout.name),
        None if first_input.join("shards").is_dir() => first_input.clone(),
        None => Path::new("results").join(&layout.name),
    };
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    if let Some(stored) = files::read_experiment(&dir)? {
        files::check_same_experiment(&dir, &stored, &resolved)?;
    }
    files::write_experiment(&dir, &resolved)?;
    let missing = missing.len();
    let mut records: Vec<EpisodeRecord> = done.into_values().collect();
    let summary = files::write_results(&dir, &layout, &mut records)?;
    Ok(MergeReport {
        dir,
        inputs: folders,
        episodes: records.len(),
        missing,
        summary,
    })
}
