//! Unknown release rate and wind direction (SPEC section 13) through the configuration and
//! the binary: the outputs, the truth drawn from the priors, old results unchanged, and every
//! bad prior refused with its key and value.

use std::path::Path;
use std::process::Command;

use seek_runner::{Experiment, Overrides, Registry, parse_experiment};
use seek_sim::{EpisodeResult, EpisodeSeeds, run_episode};

fn seek() -> Command {
    Command::new(env!("CARGO_BIN_EXE_seek"))
}

const PRIORS: &str = "release_rate = { prior = \"log-uniform\", min = 0.3, max = 3.0, levels = 4 }\n\
                      wind_angle = { prior = \"uniform\", min = -0.4, max = 0.4, levels = 3 }\n";

/// A small windy geometry; `field` goes into `[scenario.field]`, `extra` after the policies.
fn config(field: &str, extra: &str) -> String {
    format!(
        r#"name = "source-terms"
episodes = 4
seed = 7

[scenario]
grid = [31, 31]
source = [15, 4]
start = [25, 27]
max_time = 4000.0

[scenario.field]
wind = [0.0, 1.0]
lifetime = 400.0
{field}
[policies.er]
kind = "expected-rate"

[policies.blmpc]
kind = "blmpc"
max_horizon = 20

{extra}
"#
    )
}

fn parse(text: &str) -> seek_runner::Result<Experiment> {
    parse_experiment(text, "st.toml", Overrides::default(), &Registry::standard())
}

fn episodes(experiment: &Experiment, policy: usize, n: u64) -> Vec<EpisodeResult> {
    let v = &experiment.variants[0];
    let p = &v.policies[policy];
    (0..n)
        .map(|i| {
            let seeds = EpisodeSeeds::derive(experiment.seed, &v.label, &p.name, i);
            let mut r = run_episode(&v.scenario, p.policy.as_ref(), seeds).unwrap();
            r.wall_us = 0;
            r
        })
        .collect()
}

#[test]
fn a_robot_with_priors_estimates_the_world_values_and_reports_them() {
    let world =
        "[scenario.world]\nkind = \"model\"\nfield = { release_rate = 2.0, wind_angle = 0.2 }\n";
    let e = parse(&config(PRIORS, world)).unwrap();
    for policy in 0..2 {
        for r in episodes(&e, policy, 3) {
            assert!(r.found, "{r:?}");
            assert_eq!(
                (r.release_rate_true, r.wind_angle_true),
                (Some(2.0), Some(0.2))
            );
            let q = r.release_rate_mean.unwrap();
            let a = r.wind_angle_mean.unwrap();
            // The levels: 0.3, 0.646, 1.39, 3.0 and -0.4, 0, 0.4; the truth lies between.
            assert!(
                (0.3..=3.0).contains(&q) && (-0.4..=0.4).contains(&a),
                "{q} {a}"
            );
        }
    }
    // Without priors none of the four keys appear.
    let plain = parse(&config("", world)).unwrap();
    let r = &episodes(&plain, 0, 1)[0];
    assert_eq!(
        (r.release_rate_mean, r.wind_angle_mean, r.release_rate_true),
        (None, None, None)
    );
}

#[test]
fn without_a_world_table_each_episode_draws_its_truth_from_the_priors() {
    let e = parse(&config(PRIORS, "")).unwrap();
    let rs = episodes(&e, 0, 4);
    let truths: Vec<(f64, f64)> = rs
        .iter()
        .map(|r| (r.release_rate_true.unwrap(), r.wind_angle_true.unwrap()))
        .collect();
    for &(q, a) in &truths {
        assert!(
            (0.3..=3.0).contains(&q) && (-0.4..=0.4).contains(&a),
            "{q} {a}"
        );
    }
    assert!(truths.windows(2).all(|w| w[0] != w[1]), "{truths:?}");
    // Common random numbers: the other policy meets the same truths.
    let other: Vec<(f64, f64)> = episodes(&e, 1, 4)
        .iter()
        .map(|r| (r.release_rate_true.unwrap(), r.wind_angle_true.unwrap()))
        .collect();
    assert_eq!(truths, other);
}

#[test]
fn a_known_value_written_as_before_gives_the_same_episodes() {
    // wind_angle = 0 is the key's absence: the same numbers to the bit.
    let a = parse(&config("", "")).unwrap();
    let b = parse(&config("wind_angle = 0.0\n", "")).unwrap();
    assert_eq!(episodes(&a, 1, 3), episodes(&b, 1, 3));
    let c = parse(&config("wind_angle = 0.1\n", "")).unwrap();
    assert_ne!(episodes(&a, 1, 3), episodes(&c, 1, 3));
}

#[test]
fn bad_priors_name_the_key_and_the_value() {
    let cases: &[(&str, &str, &str)] = &[
        (
            "release_rate = { prior = \"log-uniform\", min = 0.0, max = 10.0, levels = 8 }\n",
            "scenario.field.release_rate.min",
            "must be > 0 for a log-uniform prior, got 0",
        ),
        (
            "release_rate = { prior = \"uniform\", min = 3.0, max = 1.0, levels = 8 }\n",
            "scenario.field.release_rate.max",
            "must be > min = 3, got 1",
        ),
        (
            "wind_angle = { prior = \"uniform\", min = -0.5, max = 0.5, levels = 1 }\n",
            "scenario.field.wind_angle.levels",
            "must be from 2 to 64, got 1",
        ),
        (
            "wind_angle = { prior = \"uniform\", min = -0.5, max = 0.5, levels = 1000000 }\n",
            "scenario.field.wind_angle.levels",
            "got 1000000",
        ),
        (
            "wind_angle = { prior = \"gaussian\", min = -0.5, max = 0.5, levels = 3 }\n",
            "scenario.field.wind_angle.prior",
            "unknown prior \"gaussian\"",
        ),
        (
            "model = \"exponential\"\nwind_angle = { prior = \"uniform\", min = -0.5, max = 0.5, levels = 3 }\n",
            "scenario.field.wind_angle",
            "the field model \"exponential\" has no parameter wind_angle",
        ),
    ];
    for (field, key, expected) in cases {
        // The exponential field has no wind: drop the plume's keys for it.
        let text = config(field, "").replace(
            if field.contains("exponential") {
                "wind = [0.0, 1.0]\nlifetime = 400.0\n"
            } else {
                "\u{0}"
            },
            "",
        );
        let e = parse(&text).unwrap_err().to_string();
        assert!(e.contains(key), "{field}: {e}");
        assert!(e.contains(expected), "{field}: {e}");
    }
    let text = config(PRIORS, "").replace("source = [15, 4]", "source = \"posterior\"");
    let e = parse(&text).unwrap_err().to_string();
    assert!(e.contains("scenario.source") && e.contains("prior"), "{e}");
}

#[test]
fn the_binary_writes_the_estimates_and_refuses_a_bad_prior_with_a_non_zero_exit() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("st.toml");
    std::fs::write(&path, config(PRIORS, "")).unwrap();
    let out = dir.path().join("out");
    let status = seek()
        .arg("run")
        .arg(&path)
        .args(["--episodes", "2", "--quiet", "--out"])
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    let folder = out.join("source-terms");
    let log = std::fs::read_to_string(folder.join("episodes.jsonl")).unwrap();
    assert_eq!(log.lines().count(), 4);
    for line in log.lines() {
        for key in [
            "release_rate_mean",
            "wind_angle_mean",
            "release_rate_true",
            "wind_angle_true",
        ] {
            assert!(line.contains(&format!("\"{key}\":")), "{key}: {line}");
        }
    }
    let csv = std::fs::read_to_string(folder.join("summary.csv")).unwrap();
    assert!(csv.lines().next().unwrap().ends_with(
        "release_rate_mean_mean,release_rate_mean_ci95,wind_angle_mean_mean,wind_angle_mean_ci95"
    ));
    let resolved = std::fs::read_to_string(folder.join("experiment.json")).unwrap();
    assert!(resolved.contains("log-uniform"), "the prior is recorded");
    // A bad prior: the key, the value, a non-zero exit, nothing written.
    let bad = dir.path().join("bad.toml");
    std::fs::write(
        &bad,
        config(
            "release_rate = { prior = \"log-uniform\", min = -1.0, max = 10.0, levels = 8 }\n",
            "",
        ),
    )
    .unwrap();
    let o = seek().arg("check").arg(&bad).output().unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("scenario.field.release_rate.min") && err.contains("-1"),
        "{err}"
    );
    assert!(!Path::new(&dir.path().join("results")).exists());
}
