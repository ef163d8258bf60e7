//! `cargo xtask slurm-check`: the cluster route of `docs/running-at-scale.md` run on a real
//! one-node Slurm. The doc's job script, submission and rerun blocks are read from the doc
//! itself ([`route`]), a cluster is started in a scratch folder ([`cluster`]), and two rounds
//! ([`rounds`]) submit the array and the dependent merge, the second with a task requeued
//! and a task killed mid-run; each merged run must equal one `seek run`.
//!
//! Where the cluster cannot run (not root, no packages and no apt-get, a daemon that does
//! not start) the check says why and skips; with `CI=true` that is an error.

use std::fs;
use std::time::Instant;

use anyhow::{Context, Result, bail, ensure};

use crate::Workspace;

mod cluster;
mod rounds;
mod route;

use cluster::{Cluster, Unavailable};
use rounds::Round;
use route::{DOC, Route};

/// Episodes per scenario and policy: 240 in all, 60 per task, a few seconds of a task to
/// stop after its first episodes and before its last (20 per task ran in under a second).
const EPISODES: u32 = 60;

/// The configuration the doc's script runs.
const CONFIG: &str = "configs/table1.toml";

/// Runs the check; `Ok` when it passed or was skipped outside CI.
pub(crate) fn check(ws: &Workspace) -> Result<()> {
    let start = Instant::now();
    let ci = std::env::var("CI").is_ok_and(|v| v == "true");
    let doc = ws.root.join(DOC);
    let route = Route::from_doc(
        &fs::read_to_string(&doc).with_context(|| format!("reading {}", doc.display()))?,
    )?;
    let skip = |why: Unavailable| -> Result<()> {
        if ci {
            bail!(
                "the slurm check must run in CI (CI=true) but cannot: {}",
                why.0
            );
        }
        eprintln!("slurm check SKIPPED: {}", why.0);
        Ok(())
    };
    if let Err(why) = cluster::install() {
        return skip(why);
    }
    let installed = start.elapsed().as_secs_f64();

    let seek = ws.seek_binary()?.to_path_buf();
    let dir = ws.scratch("slurm-check")?;
    let config = scaled_config(&fs::read_to_string(ws.root.join(CONFIG))?)?;
    fs::create_dir_all(dir.join("configs"))?;
    let config_path = dir.join(CONFIG);
    fs::write(&config_path, &config)?;
    let t = Instant::now();
    ws.seek(&[
        "run",
        path_str(&config_path)?,
        "--out",
        path_str(&dir.join("single"))?,
        "--quiet",
    ])?;
    let single = dir.join("single").join("table1");
    let episodes = crate::read_jsonl(&single.join("episodes.jsonl"))?.len();
    let single_s = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let cluster = match Cluster::start(&dir.join("cluster")) {
        Ok(c) => c,
        Err(why) => return skip(why),
    };
    eprintln!(
        "{} up in {:.0} s",
        cluster.version,
        t.elapsed().as_secs_f64()
    );

    let t = Instant::now();
    Round::new(&cluster, &route, &dir.join("plain"), &config, &seek)?.plain(&single)?;
    let plain_s = t.elapsed().as_secs_f64();
    eprintln!(
        "the array of {} tasks and the merge equal one seek run ({plain_s:.0} s)",
        rounds::TASKS
    );

    let t = Instant::now();
    Round::new(&cluster, &route, &dir.join("faults"), &config, &seek)?.faults(&single, episodes)?;
    let faults_s = t.elapsed().as_secs_f64();
    eprintln!(
        "with a task requeued and a task killed and rerun, the merge equals one seek run ({faults_s:.0} s)"
    );
    let version = cluster.version.clone();
    drop(cluster);

    eprintln!(
        "slurm check passed on {} in {:.0} s (packages {installed:.0} s, single run {single_s:.0} s, \
         plain round {plain_s:.0} s, fault round {faults_s:.0} s)",
        version,
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

/// The doc's configuration with [`EPISODES`] episodes instead of its 200.
fn scaled_config(text: &str) -> Result<String> {
    const FROM: &str = "\nepisodes = 200\n";
    ensure!(
        text.matches(FROM).count() == 1,
        "{CONFIG} no longer has one line `episodes = 200`, which the slurm check lowers"
    );
    Ok(text.replace(FROM, &format!("\nepisodes = {EPISODES}\n")))
}

/// `p` as a command-line argument.
fn path_str(p: &std::path::Path) -> Result<&str> {
    p.to_str()
        .with_context(|| format!("{} is not UTF-8", p.display()))
}
