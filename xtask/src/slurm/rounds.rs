//! The two rounds of the slurm check on a running [`Cluster`]: the doc's array and merge as
//! written, then the same with one task requeued and another killed mid-run and rerun
//! alone as the doc says. Each merged run must equal one `seek run` on every field but
//! `wall_us`.

use std::collections::BTreeMap;
use std::ffi::OsString;
use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};
use std::thread::sleep;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail, ensure};
use serde_json::Value;

use super::cluster::{Cluster, output, wait_until};
use super::route::{Route, Scale};

/// Tasks of the array (the doc has sixteen).
pub(crate) const TASKS: u32 = 4;

/// The task the fault round requeues while it runs (`scontrol requeue`, as a preemption).
const REQUEUED_TASK: u32 = 2;

/// The task the fault round kills (SIGKILL to its `seek`) and reruns as the doc says.
const KILLED_TASK: u32 = 3;

/// How long any one wait of a round may take before the check fails.
const TIMEOUT: Duration = Duration::from_secs(600);

/// The files of a run folder that must be equal byte for byte; `episodes.jsonl` is
/// compared apart, without `wall_us`.
const SAME_BYTES: [&str; 4] = [
    "experiment.json",
    "summary.csv",
    "summary.json",
    "summary.md",
];

/// One submission of the route into its own folders.
pub(crate) struct Round<'a> {
    cluster: &'a Cluster,
    route: Route,
    /// Where the jobs are submitted from: `table1.sbatch`, `configs/`, `logs/`.
    work: PathBuf,
    /// The run's folder, `<results>/table1`.
    run: PathBuf,
    /// `PATH` with the `seek` binary's folder first.
    path: OsString,
}

/// A task's episodes seen just before it was stopped.
struct Stopped {
    task: u32,
    records: Vec<Value>,
}

impl<'a> Round<'a> {
    /// Lays out `dir` for a round: the doc's script scaled to the test cluster, the
    /// configuration under `configs/`, results under `shared/results/`.
    pub(crate) fn new(
        cluster: &'a Cluster,
        route: &Route,
        dir: &Path,
        config: &str,
        seek: &Path,
    ) -> Result<Self> {
        let work = dir.join("work");
        let results = dir.join("shared").join("results");
        fs::create_dir_all(work.join("configs"))?;
        fs::create_dir_all(&results)?;
        let results_text = results.to_str().context("a results path that is UTF-8")?;
        let route = route.scaled(&Scale {
            tasks: TASKS,
            failed_task: KILLED_TASK,
            results: results_text,
        })?;
        fs::write(work.join("configs").join("table1.toml"), config)?;
        fs::write(work.join("table1.sbatch"), &route.script)?;
        let bin = seek.parent().context("the seek binary's folder")?;
        let path = std::env::join_paths(std::iter::once(bin.to_path_buf()).chain(
            std::env::split_paths(&std::env::var_os("PATH").unwrap_or_default()),
        ))?;
        Ok(Self {
            cluster,
            route,
            work,
            run: results.join("table1"),
            path,
        })
    }

    /// The doc's array and merge, nothing else: the merge must equal `single`.
    pub(crate) fn plain(&self, single: &Path) -> Result<()> {
        let (array, merge) = self.shell(&self.route.submit, &[])?;
        eprintln!("submitted array {array} and merge {merge}");
        self.explain(self.wait_completed(&merge))?;
        for task in 1..=TASKS {
            let state = self.field(&format!("{array}_{task}"), "JobState")?;
            ensure!(state == "COMPLETED", "task {task} ended {state}");
        }
        same_run(single, &self.run)
    }

    /// The doc's array and merge with task [`REQUEUED_TASK`] requeued mid-run and task
    /// [`KILLED_TASK`] killed mid-run, then rerun with the doc's rerun block: the merge
    /// must equal `single`, and the episodes the stopped tasks had written must be kept,
    /// not run again.
    pub(crate) fn faults(&self, single: &Path, episodes: usize) -> Result<()> {
        let (array, merge) = self.shell(&self.route.submit, &[])?;
        eprintln!("submitted array {array} and merge {merge}");
        let result = (|| {
            let requeued = self.stop(&array, REQUEUED_TASK, episodes, |job, pid| {
                self.requeue(job, pid)
            })?;
            eprintln!(
                "requeued task {REQUEUED_TASK} after {} episodes",
                requeued.records.len()
            );
            let killed = self.stop(&array, KILLED_TASK, episodes, |job, pid| {
                self.kill_seek(job, pid)
            })?;
            eprintln!(
                "killed task {KILLED_TASK}'s seek after {} episodes",
                killed.records.len()
            );
            let job = format!("{array}_{KILLED_TASK}");
            wait_until(
                &format!("task {KILLED_TASK} to fail"),
                TIMEOUT,
                || match self.field(&job, "JobState")?.as_str() {
                    "FAILED" => Ok(true),
                    "RUNNING" | "COMPLETING" => Ok(false),
                    other => bail!("the killed task {KILLED_TASK} ended {other}, not FAILED"),
                },
            )?;
            let (_, rerun_merge) =
                self.shell(&self.route.rerun, &[("array", &array), ("merge", &merge)])?;
            eprintln!("reran task {KILLED_TASK}; merge {rerun_merge}");
            self.wait_completed(&rerun_merge)?;
            let old = self.field(&merge, "JobState")?;
            ensure!(
                old == "CANCELLED",
                "the first merge {merge} is {old}, not CANCELLED"
            );
            let restarts = self.field(&format!("{array}_{REQUEUED_TASK}"), "Restarts")?;
            ensure!(
                restarts == "1",
                "the requeued task {REQUEUED_TASK} restarted {restarts} times, not once"
            );
            for stopped in [requeued, killed] {
                self.kept(&stopped)?;
            }
            Ok(())
        })();
        self.explain(result)?;
        same_run(single, &self.run)
    }

    /// Stops `task` of `array` between its first episode and its last: finds the task's
    /// `seek` process while it runs, waits (polling its shard, no `scontrol` in the loop)
    /// until it has written an episode, freezes it with SIGSTOP, checks that episodes are
    /// still to come, and then calls `stop` with the job id and the frozen process's pid
    /// (which must kill it or let it go on). Returns the episodes written before the freeze.
    ///
    /// The freeze is what makes this reliable: a task of the check runs its episodes in a
    /// second or two, and the two `scontrol` calls between seeing an episode and acting
    /// once took longer than the task's remaining episodes (CI saw the task complete
    /// before its kill).
    fn stop(
        &self,
        array: &str,
        task: u32,
        episodes: usize,
        stop: impl FnOnce(&str, &str) -> Result<()>,
    ) -> Result<Stopped> {
        let job = format!("{array}_{task}");
        let shard_episodes = (episodes - (task as usize - 1)).div_ceil(TASKS as usize);
        let mut pid = String::new();
        wait_until(&format!("task {task}'s seek to start"), TIMEOUT, || {
            let state = self.field(&job, "JobState")?;
            match state.as_str() {
                "PENDING" | "CONFIGURING" => return Ok(false),
                "RUNNING" => {}
                other => bail!("task {task} is {other} before its seek process was seen"),
            }
            match self.seek_pid(&job)? {
                Some(p) => {
                    pid = p;
                    Ok(true)
                }
                None => Ok(false),
            }
        })?;
        let deadline = Instant::now() + TIMEOUT;
        let mut seen = self.shard_records(task)?;
        while seen.is_empty() {
            ensure!(
                Instant::now() < deadline,
                "timed out after {} s waiting for task {task} to write an episode",
                TIMEOUT.as_secs()
            );
            ensure!(
                Path::new(&format!("/proc/{pid}")).exists(),
                "task {task}'s seek (pid {pid}) ended before an episode was seen"
            );
            sleep(Duration::from_millis(2));
            seen = self.shard_records(task)?;
        }
        output(std::process::Command::new("kill").args(["-STOP", &pid])).with_context(|| {
            format!("freezing task {task}'s seek (pid {pid}) after its first episodes")
        })?;
        let records = self.shard_records(task)?;
        ensure!(
            records.len() < shard_episodes,
            "task {task} had written all {shard_episodes} episodes when it was frozen; give \
             the check more episodes"
        );
        stop(&job, &pid)?;
        Ok(Stopped { task, records })
    }

    /// The pid of job `job`'s `seek` process, if it has one now.
    fn seek_pid(&self, job: &str) -> Result<Option<String>> {
        // listpids takes the task's own job id, not ARRAY_TASK; it fails between the job's
        // start and its step's, which is "not yet".
        let id = self.field(job, "JobId")?;
        let Ok(pids) = self.cluster.run("scontrol", &["listpids", &id]) else {
            return Ok(None);
        };
        let seek: Vec<&str> = pids
            .lines()
            .skip(1)
            .filter_map(|l| l.split_whitespace().next())
            .filter(|pid| {
                fs::read_to_string(format!("/proc/{pid}/comm")).is_ok_and(|c| c.trim() == "seek")
            })
            .collect();
        match seek.as_slice() {
            [] => Ok(None),
            [pid] => Ok(Some((*pid).to_owned())),
            _ => bail!(
                "job {job} runs {} seek processes, not one:\n{pids}",
                seek.len()
            ),
        }
    }

    /// Requeues job `job` (as a preemption), then lets its frozen `seek` (pid `pid`) take
    /// the signals Slurm sends it.
    fn requeue(&self, job: &str, pid: &str) -> Result<()> {
        self.cluster.run("scontrol", &["requeue", job])?;
        output(std::process::Command::new("kill").args(["-CONT", pid])).map(drop)
    }

    /// Sends SIGKILL to the `seek` process `pid` of job `job`, as a crash or the OOM killer
    /// would (a frozen process takes it too).
    fn kill_seek(&self, job: &str, pid: &str) -> Result<()> {
        output(std::process::Command::new("kill").args(["-KILL", pid]))
            .with_context(|| format!("killing job {job}'s seek"))
            .map(drop)
    }

    /// Checks that the episodes a task had written before it was stopped are in its final
    /// shard unchanged, `wall_us` included: `--resume` kept them instead of running them
    /// again (a rerun episode would not take the same microseconds).
    fn kept(&self, stopped: &Stopped) -> Result<()> {
        let now: BTreeMap<String, Value> = self
            .shard_records(stopped.task)?
            .into_iter()
            .map(|r| (episode_key(&r), r))
            .collect();
        for before in &stopped.records {
            let found = now.get(&episode_key(before));
            ensure!(
                found == Some(before),
                "task {}'s episode {} was not kept by --resume: before {before}, after {found:?}",
                stopped.task,
                episode_key(before)
            );
        }
        Ok(())
    }

    /// The complete lines of shard `task`'s `episodes.jsonl` (none before it exists).
    fn shard_records(&self, task: u32) -> Result<Vec<Value>> {
        let path = self
            .run
            .join("shards")
            .join(format!("{task}-of-{TASKS}"))
            .join("episodes.jsonl");
        let text = match fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
            Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
        };
        // A line being written has no newline yet.
        let complete = &text[..text.rfind('\n').map_or(0, |i| i + 1)];
        complete
            .lines()
            .map(|l| serde_json::from_str(l).with_context(|| format!("{}: {l}", path.display())))
            .collect()
    }

    /// Runs a block of the doc with bash in the submission folder (`seek` on `PATH`,
    /// `vars` set) and returns the `array` and `merge` it leaves set.
    fn shell(&self, block: &str, vars: &[(&str, &str)]) -> Result<(String, String)> {
        let script =
            format!("set -euo pipefail\n{block}printf '%s %s\\n' \"${{array}}\" \"${{merge}}\"\n");
        let mut cmd = self.cluster.command("bash");
        cmd.current_dir(&self.work)
            .env("PATH", &self.path)
            .envs(vars.iter().copied())
            .arg("-c")
            .arg(&script);
        let out = output(&mut cmd).with_context(|| format!("running the doc's block:\n{block}"))?;
        let ids: Vec<&str> = out.split_whitespace().collect();
        let [array, merge] = ids.as_slice() else {
            bail!("the doc's block left array and merge unset or printed more:\n{block}\n{out}")
        };
        Ok(((*array).to_owned(), (*merge).to_owned()))
    }

    /// Waits until the merge job `merge` has completed; fails if it ends otherwise or its
    /// dependency can no longer be met.
    fn wait_completed(&self, merge: &str) -> Result<()> {
        wait_until(&format!("the merge job {merge}"), TIMEOUT, || {
            match self.field(merge, "JobState")?.as_str() {
                "COMPLETED" => Ok(true),
                "PENDING" => {
                    let reason = self.field(merge, "Reason")?;
                    ensure!(
                        reason != "DependencyNeverSatisfied",
                        "the merge job {merge} can never start: a task it waits for failed"
                    );
                    Ok(false)
                }
                "RUNNING" | "CONFIGURING" | "COMPLETING" => Ok(false),
                other => bail!("the merge job {merge} ended {other}"),
            }
        })
    }

    fn field(&self, job: &str, name: &str) -> Result<String> {
        self.cluster.job_field(job, name)
    }

    /// `result` with the queue and the logs after its error, if any.
    fn explain<T>(&self, result: Result<T>) -> Result<T> {
        result.map_err(|e| anyhow::anyhow!("{e:#}\n\n{}", self.diagnostics()))
    }

    /// The queue and the jobs' logs, to explain a failure.
    fn diagnostics(&self) -> String {
        let mut text = format!("round in {}\n{}", self.work.display(), self.cluster.queue());
        let logs = fs::read_dir(self.work.join("logs"))
            .into_iter()
            .chain(fs::read_dir(&self.work))
            .flatten()
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|e| e == "out"));
        for log in logs {
            let body = fs::read_to_string(&log).unwrap_or_default();
            let _ = write!(text, "\n--- {}\n{}", log.display(), body.trim_end());
        }
        text.push_str(&self.cluster.log_tails());
        text
    }
}

/// Which episode a record is: scenario, policy and index.
fn episode_key(r: &Value) -> String {
    format!("{}/{}/{}", r["scenario"], r["policy"], r["episode"])
}

/// Checks that the run in `merged` is the run in `single`: the configuration and the
/// summaries byte for byte, the episodes in order on every field but `wall_us`.
pub(crate) fn same_run(single: &Path, merged: &Path) -> Result<()> {
    for name in SAME_BYTES {
        let a = fs::read(single.join(name)).with_context(|| format!("single run's {name}"))?;
        let b = fs::read(merged.join(name)).with_context(|| format!("merged run's {name}"))?;
        ensure!(
            a == b,
            "{name} of the merged run {} differs from the single run's",
            merged.display()
        );
    }
    let a = episodes(&single.join("episodes.jsonl"))?;
    let b = episodes(&merged.join("episodes.jsonl"))?;
    ensure!(
        a.len() == b.len(),
        "the merged run has {} episodes, the single run {}",
        b.len(),
        a.len()
    );
    if let Some(i) = (0..a.len()).find(|&i| a[i] != b[i]) {
        bail!(
            "episode {} of the merged run differs from the single run's (wall_us aside):\n\
             single {}\nmerged {}",
            i + 1,
            a[i],
            b[i]
        );
    }
    Ok(())
}

/// The episodes of `path` in file order, each without `wall_us`.
fn episodes(path: &Path) -> Result<Vec<Value>> {
    crate::read_jsonl(path)?
        .into_iter()
        .map(|mut r| {
            r.as_object_mut()
                .and_then(|o| o.remove("wall_us"))
                .with_context(|| format!("{}: an episode without wall_us", path.display()))?;
            Ok(r)
        })
        .collect()
}
