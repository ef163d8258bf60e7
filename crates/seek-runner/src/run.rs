//! Running an experiment: every episode in parallel, recorded as it finishes.
//!
//! Each episode draws from its own streams, `EpisodeSeeds::derive(seed, scenario, policy,
//! episode)`, so its result does not depend on the thread that runs it, on the order
//! episodes run in, on `--threads` or on `--shard`: only `wall_us` differs between runs.
//!
//! A shard `K/N` (`1 <= K <= N`) runs the episodes at positions `K - 1, K - 1 + N, ...` of
//! the canonical order (round robin, so every shard gets a similar mix of scenarios and
//! policies) into `DIR/<name>/shards/K-of-N/`; `seek merge` joins the shards.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;

use rayon::iter::{ParallelBridge, ParallelIterator};

use crate::experiment::{Experiment, Job, Layout};
use crate::files::{self, EPISODES, EpisodeLog};
use crate::lock::RunLock;
use crate::record::EpisodeRecord;
use crate::summary::Summary;
use crate::{Error, Result};

/// One of `count` parts of an experiment's episodes, `1 <= index <= count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// Which part, from 1.
    pub index: usize,
    /// How many parts.
    pub count: usize,
}

impl Shard {
    /// Whether the episode at `position` of the canonical order belongs to this shard.
    #[must_use]
    pub fn contains(self, position: usize) -> bool {
        position % self.count == self.index - 1
    }

    /// The shard's folder name, `K-of-N`.
    #[must_use]
    pub fn folder(self) -> String {
        format!("{}-of-{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = Error;

    /// `K/N` with `1 <= K <= N`.
    fn from_str(s: &str) -> Result<Self> {
        let bad = || {
            Error::Usage(format!(
                "--shard must be K/N with 1 <= K <= N (shards count from 1), got {s}"
            ))
        };
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let index: usize = k.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if index == 0 || index > count {
            return Err(bad());
        }
        Ok(Self { index, count })
    }
}

/// How to run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunOptions {
    /// The folder under which `<name>/` is written (`results` by default).
    pub out: PathBuf,
    /// Worker threads (`None`: one per core).
    pub threads: Option<usize>,
    /// Continue the run already in the folder, skipping the episodes it has.
    pub resume: bool,
    /// Run one part of the episodes only.
    pub shard: Option<Shard>,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            out: PathBuf::from("results"),
            threads: None,
            resume: false,
            shard: None,
        }
    }
}

/// Watches a run (a progress bar, say); both hooks are optional.
pub trait Progress {
    /// `pending` episodes are about to run (`done` are already recorded).
    fn start(&mut self, _pending: usize, _done: usize) {}
    /// An episode finished and was recorded.
    fn episode(&mut self, _record: &EpisodeRecord) {}
}

/// The progress that shows nothing.
impl Progress for () {}

/// What a run did.
#[derive(Debug, Clone, PartialEq)]
pub struct RunReport {
    /// The folder holding the results.
    pub dir: PathBuf,
    /// Episodes this run (or shard) is responsible for.
    pub total: usize,
    /// Episodes found already recorded (`--resume`).
    pub skipped: usize,
    /// Episodes run now.
    pub ran: usize,
    /// The summary written.
    pub summary: Summary,
    /// The holder's record of a lock left by a run that died holding the folder (killed,
    /// say), which this run took over; `None` when the folder was free.
    pub stale_lock: Option<String>,
}

/// The folder of a run: `out/<name>/`, or `out/<name>/shards/K-of-N/` for a shard.
#[must_use]
pub fn run_dir(out: &Path, name: &str, shard: Option<Shard>) -> PathBuf {
    let dir = out.join(name);
    match shard {
        Some(s) => dir.join("shards").join(s.folder()),
        None => dir,
    }
}

/// Checks records read from a run folder against the layout: each must be one of `wanted`,
/// at most once (an identical duplicate is dropped).
pub(crate) fn check_records(
    path: &Path,
    layout: &Layout,
    wanted: &dyn Fn(Job) -> bool,
    records: Vec<EpisodeRecord>,
) -> Result<HashMap<Job, EpisodeRecord>> {
    let mut done: HashMap<Job, EpisodeRecord> = HashMap::with_capacity(records.len());
    for (i, r) in records.into_iter().enumerate() {
        let job = layout
            .find_job(&r.scenario, &r.policy, r.episode)
            .filter(|&j| wanted(j))
            .ok_or_else(|| Error::Record {
                path: path.to_owned(),
                line: i + 1,
                message: format!(
                    "episode {} of policy {} in scenario {} is not one this run has",
                    r.episode, r.policy, r.scenario
                ),
            })?;
        if r.seed != layout.seed {
            return Err(Error::Record {
                path: path.to_owned(),
                line: i + 1,
                message: format!(
                    "recorded with seed {}, this run's is {}",
                    r.seed, layout.seed
                ),
            });
        }
        match done.get(&job) {
            Some(previous) if !previous.same_episode(&r) => {
                return Err(Error::Mismatch(format!(
                    "{}: episode {} of policy {} in scenario {} is recorded twice with different results",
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
    Ok(done)
}

/// Runs one episode.
///
/// # Errors
/// [`Error::Episode`] if the simulator or the policy fails.
pub fn run_job(experiment: &Experiment, job: Job) -> Result<EpisodeRecord> {
    let variant = &experiment.variants[job.variant];
    let policy = &variant.policies[job.policy];
    let seeds = experiment.seeds(job);
    let result = seek_sim::run_episode(&variant.scenario, policy.policy.as_ref(), seeds).map_err(
        |cause| Error::Episode {
            scenario: variant.label.clone(),
            policy: policy.name.clone(),
            episode: job.episode,
            cause,
        },
    )?;
    Ok(EpisodeRecord::new(
        &variant.label,
        &policy.name,
        job.episode,
        experiment.seed,
        seeds,
        &result,
    ))
}

/// Runs `experiment` as `options` say, reporting to `progress`, and writes its results.
///
/// # Errors
/// A folder that holds another experiment's results, or results without `resume`; I/O
/// errors; an episode that fails (the episodes finished before it stay recorded, and
/// `resume` continues from them).
pub fn run_experiment(
    experiment: &Experiment,
    options: &RunOptions,
    progress: &mut dyn Progress,
) -> Result<RunReport> {
    let dir = run_dir(&options.out, &experiment.name, options.shard);
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    // One writer per folder, from the first read to the last write.
    let lock = RunLock::acquire(&dir, "seek run")?;
    let resolved = experiment.resolved();
    let layout = experiment.layout();
    let episodes_path = dir.join(EPISODES);
    let existing = files::read_episodes(&episodes_path, options.resume)?;
    // A folder without episodes may be reused by any configuration.
    if let Some(stored) = files::read_experiment(&dir)?.filter(|_| !existing.is_empty()) {
        files::check_same_experiment(&dir, &stored, &resolved)?;
    }
    if !options.resume && !existing.is_empty() {
        return Err(Error::Usage(format!(
            "{} already holds {} episodes: pass --resume to continue that run, or use another --out",
            dir.display(),
            existing.len()
        )));
    }
    files::write_experiment(&dir, &resolved)?;
    let all = layout.jobs();
    let position: HashMap<Job, usize> = all.iter().enumerate().map(|(i, &j)| (j, i)).collect();
    let shard = options.shard;
    let mine = |j: Job| shard.is_none_or(|s| s.contains(position[&j]));
    let done = check_records(&episodes_path, &layout, &mine, existing)?;
    if !options.resume {
        // Start from an empty log (a file left without records, say).
        files::write_atomic(&episodes_path, b"")?;
    }
    let pending: Vec<Job> = all
        .iter()
        .copied()
        .filter(|&j| mine(j) && !done.contains_key(&j))
        .collect();
    let total = all.iter().filter(|&&j| mine(j)).count();
    let skipped = done.len();
    let mut records: Vec<EpisodeRecord> = done.into_values().collect();
    progress.start(pending.len(), skipped);

    let mut log = EpisodeLog::open(&episodes_path)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.threads.unwrap_or(0))
        .build()
        .map_err(|e| Error::Usage(format!("cannot start worker threads: {e}")))?;
    let cancel = AtomicBool::new(false);
    let (tx, rx) = mpsc::channel::<Result<EpisodeRecord>>();
    let mut first_error: Option<Error> = None;
    let ran = std::thread::scope(|scope| {
        let cancel = &cancel;
        let jobs = pending.clone();
        scope.spawn(move || {
            pool.install(|| {
                jobs.into_iter().par_bridge().for_each_with(tx, |tx, job| {
                    if cancel.load(Ordering::Relaxed) {
                        return;
                    }
                    let result = run_job(experiment, job);
                    if result.is_err() {
                        cancel.store(true, Ordering::Relaxed);
                    }
                    // The receiver lives until every sender is gone.
                    let _ = tx.send(result);
                });
            });
        });
        let mut ran = 0usize;
        for message in rx {
            match message.and_then(|r| log.append(&r).map(|()| r)) {
                Ok(record) => {
                    ran += 1;
                    progress.episode(&record);
                    records.push(record);
                }
                Err(e) => {
                    cancel.store(true, Ordering::Relaxed);
                    first_error.get_or_insert(e);
                }
            }
        }
        ran
    });
    if let Some(e) = first_error {
        return Err(e);
    }
    let summary = files::write_results(&dir, &layout, &mut records)?;
    Ok(RunReport {
        dir,
        total,
        skipped,
        ran,
        summary,
        stale_lock: lock.stale().map(str::to_owned),
    })
}

#[cfg(test)]
mod tests {
    use serde::Deserialize;

    use seek_core::Cell;
    use seek_policy::{Plan, Policy, SearchState};

    use super::*;
    use crate::registry::build_from;
    use crate::{Overrides, Registry, parse_experiment};

    /// Goes east, three steps per measurement.
    #[derive(Debug)]
    struct East;

    impl Policy for East {
        fn plan(&self, s: &SearchState<'_>, _: &mut dyn rand::Rng) -> seek_policy::Result<Plan> {
            let w = s.model.grid().width();
            let mut at = s.robot;
            let steps = (0..3)
                .map(|_| {
                    at = Cell::new((at.x + 1).min(w - 1), at.y);
                    at
                })
                .collect();
            Ok(Plan::new(steps))
        }
    }

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct NoParams {}

    fn east() -> Registry {
        Registry::empty().with("east", |t| {
            build_from(t, |_: NoParams| Ok::<_, String>(East))
        })
    }

    /// Source 7 cells east of the start, 3 steps per measurement: measurements at x = 0, 3,
    /// 6 and the 7th step finds the source, so 7 steps, 3 measurements and a search time of
    /// 7 * 2 s + 3 * 4 s = 26 s with `move_time = 2` and `dt = 4`; every episode is the same.
    #[test]
    fn metrics_and_summary_of_a_hand_made_episode() {
        let text = r#"
name = "east"
episodes = 3
seed = 1
[scenario]
grid = [10, 3]
start = [0, 1]
source = [7, 1]
move_time = 2.0
[scenario.sensor]
model = "poisson"
dt = 4.0
[policies.east]
kind = "east"
"#;
        let experiment =
            parse_experiment(text, "east.toml", Overrides::default(), &east()).unwrap();
        let r = run_job(&experiment, experiment.jobs()[1]).unwrap();
        assert!(r.found);
        assert_eq!((r.trajectory_length, r.moves, r.measurements), (7, 7, 3));
        assert_eq!(r.search_time, 26.0);
        assert_eq!((r.start, r.source), (Cell::new(0, 1), Cell::new(7, 1)));
        assert_eq!(
            (r.scenario.as_str(), r.policy.as_str(), r.episode),
            ("default", "east", 1)
        );

        let out = tempfile::tempdir().unwrap();
        let options = RunOptions {
            out: out.path().to_owned(),
            threads: Some(2),
            ..RunOptions::default()
        };
        let report = run_experiment(&experiment, &options, &mut ()).unwrap();
        assert_eq!((report.total, report.ran, report.skipped), (3, 3, 0));
        let row = &report.summary.rows[0];
        assert_eq!((row.episodes, row.found, row.found_rate), (3, 3, Some(1.0)));
        let t = row.search_time.unwrap();
        assert_eq!((t.mean, t.ci95), (26.0, Some(0.0)));
        let csv = std::fs::read_to_string(report.dir.join("summary.csv")).unwrap();
        assert!(csv.starts_with("scenario,policy,episodes,found,found_rate,trajectory_length_mean,trajectory_length_ci95,"));
        assert!(
            csv.contains("\ndefault,east,3,3,1,7,0,7,0,3,0,26,0,"),
            "{csv}"
        );
        // The same folder again: refused without --resume, a no-op with it.
        assert!(matches!(
            run_experiment(&experiment, &options, &mut ()),
            Err(Error::Usage(_))
        ));
        let again = run_experiment(
            &experiment,
            &RunOptions {
                resume: true,
                ..options.clone()
            },
            &mut (),
        )
        .unwrap();
        assert_eq!((again.ran, again.skipped), (0, 3));
        assert_eq!(again.summary, report.summary);
    }

    #[test]
    fn shards_parse_and_partition() {
        let s: Shard = "2/3".parse().unwrap();
        assert_eq!((s.index, s.count, s.folder().as_str()), (2, 3, "2-of-3"));
        assert!(s.contains(1) && s.contains(4) && !s.contains(0) && !s.contains(2));
        for bad in ["0/3", "4/3", "3", "a/b", "1/0", ""] {
            let e = bad.parse::<Shard>().unwrap_err().to_string();
            assert!(e.contains("--shard"), "{e}");
        }
        // Every position in exactly one shard.
        let shards: Vec<Shard> = (1..=3).map(|k| Shard { index: k, count: 3 }).collect();
        for p in 0..20 {
            assert_eq!(shards.iter().filter(|s| s.contains(p)).count(), 1);
        }
    }
}
