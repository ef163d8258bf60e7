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
///
/// A replay row reads a movie that a clean checkout does not hold (`cargo xtask robustness`
/// records it): such a configuration is validated with its replay pointed at a short movie
/// recorded, as the xtask does, from the configuration's own `puff` row, so that the replay
/// row's keys and its grid are checked too.
#[test]
fn shipped_configurations_validate() {
    let registry = Registry::standard();
    let tmp = tempfile::tempdir().unwrap();
    let mut n = 0;
    let mut replays = 0;
    for entry in std::fs::read_dir(repo().join("configs")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(&path).unwrap();
        let text = if text.contains("kind = \"replay\"") {
            replays += 1;
            let without_replay: String = text
                .lines()
                .filter(|l| !l.contains("kind = \"replay\""))
                .map(|l| format!("{l}\n"))
                .collect();
            let recording =
                parse_experiment(&without_replay, &origin, Overrides::default(), &registry)
                    .unwrap_or_else(|e| panic!("{e}"));
            let movie = seek_runner::movie::record(&recording, Some("puff"), 0, 3, 1.0)
                .unwrap_or_else(|e| panic!("{origin}: recording its puff row: {e}"));
            let movie_path = tmp.path().join("movie.npy");
            seek_runner::movie::write_npy(&movie, &movie_path).unwrap();
            let pointed: String = text
                .lines()
                .map(|l| {
                    if l.contains("kind = \"replay\"") {
                        let at = l.find("path = \"").expect("a replay row names its path") + 8;
                        let end = at + l[at..].find('"').unwrap();
                        format!("{}{}{}\n", &l[..at], movie_path.display(), &l[end..])
                    } else {
                        format!("{l}\n")
                    }
                })
                .collect();
            pointed
        } else {
            text
        };
        if let Err(e) = parse_experiment(&text, &origin, Overrides::default(), &registry) {
            panic!("{e}");
        }
        n += 1;
    }
    assert!(n >= 1);
    assert!(replays >= 1, "configs/robustness.toml has a replay row");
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

[policies.random-walk]
kind = "random-walk"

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

/// Every standard kind runs from a configuration, and refuses a bad parameter naming it.
#[test]
fn every_policy_kind_runs_and_names_its_bad_parameters() {
    let registry = Registry::standard();
    let kinds: Vec<&str> = registry.policies.names().collect();
    assert_eq!(
        kinds,
        [
            "blmpc",
            "expected-rate",
            "infotaxis",
            "entrotaxis",
            "space-aware-infotaxis",
            "thompson",
            "random-walk",
            "perseus",
            "tree-search"
        ]
    );
    let config = |kind: &str, extra: &str| {
        format!(
            "name = \"kinds\"\nepisodes = 2\nseed = 3\n[scenario]\ngrid = [11, 11]\nstart = [1, 1]\nsource = [8, 9]\nmax_time = 600.0\n[policies.p]\nkind = \"{kind}\"\n{extra}\n"
        )
    };
    let tmp = tempfile::tempdir().unwrap();
    for kind in &kinds {
        // Perseus solves on its first decision (a small solve keeps the test quick) and
        // tabulates at most eight outcomes: three hit categories rather than counts.
        let extra = if *kind == "perseus" {
            "episodes = 5\nstages = 5\nrounds = 1\n[scenario.sensor]\nmodel = \"truncated\"\ncategories = 3"
        } else {
            ""
        };
        let experiment = parse_experiment(
            &config(kind, extra),
            "kinds.toml",
            Overrides::default(),
            &registry,
        )
        .unwrap();
        let report = run_experiment(
            &experiment,
            &RunOptions {
                out: tmp.path().join(kind),
                threads: Some(2),
                ..RunOptions::default()
            },
            &mut (),
        )
        .unwrap();
        assert_eq!(report.ran, 2, "{kind}");
        assert_eq!(report.summary.rows[0].policy, "p");
    }
    for (kind, extra, key) in [
        ("blmpc", "alpha = 2", "policies.p.alpha = 2"),
        ("blmpc", "solver = \"fast\"", "policies.p.solver = \"fast\""),
        (
            "blmpc",
            "team_horizon = \"team\"",
            "policies.p.team_horizon = \"team\"",
        ),
        (
            "blmpc",
            "team_max_horizon = 0",
            "policies.p.team_max_horizon = 0",
        ),
        (
            "blmpc",
            "team_information = -3.0",
            "policies.p.team_information = -3.0",
        ),
        (
            "blmpc",
            "team_min_horizon = 50",
            "policies.p.team_min_horizon = 50",
        ),
        (
            "blmpc",
            "team_spacing = -1.0",
            "policies.p.team_spacing = -1.0",
        ),
        (
            "expected-rate",
            "tie_tolerance = 1.0",
            "policies.p.tie_tolerance = 1.0",
        ),
        (
            "infotaxis",
            "tie_tolerance = -1.0",
            "policies.p.tie_tolerance = -1.0",
        ),
        ("random-walk", "steps = 3", "policies.p.steps = 3"),
        (
            "perseus",
            "exploration = 2.0",
            "policies.p.exploration = 2.0",
        ),
    ] {
        let e = parse_experiment(
            &config(kind, extra),
            "kinds.toml",
            Overrides::default(),
            &registry,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with(&format!("kinds.toml:11: {key}: ")),
            "{kind}: {e}"
        );
    }
}

/// `configs/table1.toml` is SPEC section 8's experiment.
#[test]
fn table1_is_spec_section_8() {
    let e = load_experiment(
        &repo().join("configs/table1.toml"),
        Overrides::default(),
        &Registry::standard(),
    )
    .unwrap();
    assert_eq!((e.name.as_str(), e.seed), ("table1", 2021));
    let resolved = e.resolved();
    let labels: Vec<&str> = e.variants.iter().map(|v| v.label.as_str()).collect();
    assert_eq!(labels, ["without-wind", "with-wind"]);
    for (i, (wind, source, start)) in [
        ([0.0, 0.0], [15, 85], [85, 15]),
        ([0.0, 1.0], [50, 10], [85, 95]),
    ]
    .into_iter()
    .enumerate()
    {
        let v = &resolved["variants"][i];
        assert_eq!(v["episodes"], 200);
        let s = &v["scenario"];
        assert_eq!(s["grid"], serde_json::json!([101, 101]));
        assert_eq!(s["connectivity"], 4);
        assert_eq!(
            (s["move_time"].as_f64(), s["max_time"].as_f64()),
            (Some(1.0), Some(20000.0))
        );
        assert_eq!(
            s["sensor"],
            serde_json::json!({"model": "poisson", "dt": 5.0})
        );
        assert_eq!(
            s["field"],
            serde_json::json!({"model": "plume", "release_rate": 1.0, "lifetime": 2500.0,
                "diffusivity": 1.0, "wind": wind, "sensor_size": 1.0})
        );
        assert_eq!(s["source"], serde_json::json!(source));
        assert_eq!(s["start"], serde_json::json!(start));
        let p = &v["policies"];
        assert_eq!(
            (p[0]["name"].as_str(), p[0]["kind"].as_str()),
            (Some("blmpc"), Some("blmpc"))
        );
        assert_eq!(
            p[0]["params"],
            serde_json::json!({"alpha": 0.5, "lambda": 0.8, "kappa": 10.0,
                "measurement_cost": 5.0, "max_horizon": 40, "horizon_entropy": "bits"})
        );
        assert_eq!(p[1]["kind"], "expected-rate");
    }
}
