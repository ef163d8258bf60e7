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

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::experiment::Layout;
use crate::files::{self, EPISODES, EXPERIMENT};
use crate::lock::RunLock;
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
    let layout = Layout::from_resolved(&resolved).map_err(|cause| Error::Json {
        path: folders[0].join(EXPERIMENT),
        cause,
    })?;
    let mut done = HashMap::new();
    for f in &folders {
        let path = f.join(EPISODES);
        let records = files::read_episodes(&path, false)?;
        for (job, r) in check_records(&path, &layout, &|_| true, records)? {
            match done.get(&job) {
                Some(previous) if !r.same_episode(previous) => {
                    return Err(Error::Mismatch(format!(
                        "{}: episode {} of policy {} in scenario {} differs from the same episode in another folder",
                        path.display(),
                        r.episode,
                        r.policy,
                        r.scenario
                    )));
                }
                Some(_) => {}
                None => {
                    done.insert(job, r);
                }
            }
        }
    }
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
    let _lock = RunLock::acquire(&dir, "seek merge")?;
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

#[cfg(test)]
mod tests {
    use seek_core::Cell;

    use super::*;
    use crate::files::{EpisodeLog, write_experiment};

    fn record(episode: u64, steps: usize) -> EpisodeRecord {
        EpisodeRecord {
            scenario: "s".into(),
            policy: "p".into(),
            episode,
            seed: 1,
            trajectory_length: steps,
            moves: steps,
            measurements: 1,
            search_time: steps as f64 + 5.0,
            found: true,
            final_entropy: 0.5,
            wall_us: episode * 7 + steps as u64,
            start: Cell::new(0, 0),
            source: Cell::new(2, 0),
            world_seed: 3,
            run_seed: 4,
            unproven_plans: 0,
            release_rate_mean: None,
            wind_angle_mean: None,
            release_rate_true: None,
            wind_angle_true: None,
            contradicted: false,
            robots: None,
            rounds: None,
            sources: None,
            sources_found: None,
        }
    }

    fn folder(root: &Path, name: &str, records: &[EpisodeRecord]) -> PathBuf {
        let dir = root.join(name);
        std::fs::create_dir_all(&dir).unwrap();
        let resolved = serde_json::json!({
            "name": "m", "seed": 1,
            "variants": [{"label": "s", "episodes": 3, "policies": [{"name": "p"}]}],
        });
        write_experiment(&dir, &resolved).unwrap();
        let mut log = EpisodeLog::open(&dir.join(EPISODES)).unwrap();
        for r in records {
            log.append(r).unwrap();
        }
        dir
    }

    #[test]
    fn overlapping_parts_merge_once_and_conflicts_are_refused() {
        let tmp = tempfile::tempdir().unwrap();
        let a = folder(tmp.path(), "a", &[record(2, 4), record(0, 3)]);
        // Episode 2 again, with another wall time: the same episode.
        let mut again = record(2, 4);
        again.wall_us = 999;
        let b = folder(tmp.path(), "b", &[again, record(1, 6)]);
        let out = tmp.path().join("out");
        let report = merge_runs(&[a.clone(), b], Some(&out), false).unwrap();
        assert_eq!((report.episodes, report.missing), (3, 0));
        let merged = files::read_episodes(&out.join("m").join(EPISODES), false).unwrap();
        let order: Vec<u64> = merged.iter().map(|r| r.episode).collect();
        assert_eq!(order, [0, 1, 2], "canonical order");

        let c = folder(tmp.path(), "c", &[record(1, 7)]);
        let e = merge_runs(
            &[a.clone(), c.clone(), tmp.path().join("b")],
            Some(&out),
            false,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("differs"), "{e}");

        let e = merge_runs(std::slice::from_ref(&a), Some(&out), false)
            .unwrap_err()
            .to_string();
        assert!(e.contains("1 of 3 episodes are missing"), "{e}");
        let partial = merge_runs(&[a], Some(&tmp.path().join("p")), true).unwrap();
        assert_eq!((partial.episodes, partial.missing), (2, 1));

        let foreign = folder(tmp.path(), "d", &[record(5, 1)]);
        let e = merge_runs(&[foreign], Some(&out), true)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(":1: episode 5 of policy p in scenario s is not one this run has"),
            "{e}"
        );
    }
}
