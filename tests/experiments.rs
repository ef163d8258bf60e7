//! Configurations through the runner with the workspace's real policies: the shipped
//! configurations, and results that depend on the seed alone.
//!
//! The tests that drive the `seek` binary itself are in `crates/seek-runner/tests/cli.rs`,
//! where Cargo builds the binary for them and hands over its path.

use std::path::{Path, PathBuf};

use seek_runner::{
    EpisodeRecord, Overrides, Registry, RunOptions, Shard, load_experiment, merge_runs,
    parse_experiment, run_experiment,
};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Every configuration in `configs/` validates with the standard policies.
#[test]
fn shipped_configurations_validate() {
    let mut n = 0;
    for entry in std::fs::read_dir(repo().join("configs")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            if let Err(e) = load_experiment(&path, Overrides::default(), &Registry::standard()) {
                panic!("{e}");
            }
            n += 1;
        }
    }
    assert!(n >= 1);
}

const SWEEP: &str = r#"
name = "mixed"
episodes = 5
seed = 99

[scenario]
grid = [13, 11]
source = "uniform"
start = "uniform"
min_start_distance = 4.0
max_time = 1000.0

[policies.blmpc]
kind = "blmpc"
solver = "bounded"
node_limit = 20000

[policies.map-2]
kind = "scaffold-map"
steps = 2

[sweep]
"scenario.field.wind" = [[0.0, 0.0], [1.0, 0.0]]
"scenario.connectivity" = [4, 8]
"#;

fn episodes(dir: &Path) -> Vec<EpisodeRecord> {
    seek_runner::files::read_episodes(&dir.join("episodes.jsonl"), false).unwrap()
}

fn same(a: &[EpisodeRecord], b: &[EpisodeRecord]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.same_episode(y))
}

/// One thread, three threads, and two shards merged: the same episodes, in the same
/// canonical order, and the same summary.
#[test]
fn results_depend_on_the_seed_alone() {
    let registry = Registry::standard();
    let experiment =
        parse_experiment(SWEEP, "mixed.toml", Overrides::default(), &registry).unwrap();
    assert_eq!(experiment.variants.len(), 4);
    let tmp = tempfile::tempdir().unwrap();
    let run = |out: &str, threads: usize, shard: Option<Shard>| {
        run_experiment(
            &experiment,
            &RunOptions {
                out: tmp.path().join(out),
                threads: Some(threads),
                resume: false,
                shard,
            },
            &mut (),
        )
        .unwrap()
    };
    let one = run("one", 1, None);
    let three = run("three", 3, None);
    assert_eq!(one.summary, three.summary);
    let a = episodes(&one.dir);
    assert_eq!(a.len(), 4 * 2 * 5);
    assert!(same(&a, &episodes(&three.dir)));
    for k in 1..=2 {
        let part = run("sharded", 2, Some(Shard { index: k, count: 2 }));
        assert_eq!(part.total, 20);
    }
    let merged = merge_runs(&[tmp.path().join("sharded/mixed")], None, false).unwrap();
    assert_eq!((merged.episodes, merged.missing), (40, 0));
    assert_eq!(merged.summary, one.summary);
    assert!(same(&a, &episodes(&merged.dir)));

    // Another seed, other episodes.
    let other = parse_experiment(
        SWEEP,
        "mixed.toml",
        Overrides {
            seed: Some(100),
            episodes: None,
        },
        &registry,
    )
    .unwrap();
    let moved = run_experiment(
        &other,
        &RunOptions {
            out: tmp.path().join("other"),
            threads: Some(2),
            ..RunOptions::default()
        },
        &mut (),
    )
    .unwrap();
    assert!(!same(&a, &episodes(&moved.dir)));
}
