//! The worked example end to end: its own binary runs `beacon.toml` (a field, a sensor, a
//! reward term and a policy of this crate) into a results folder, and a bad key in one of
//! its tables is reported exactly like a bad key in a built-in one.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn binary() -> Command {
    Command::new(env!("CARGO_BIN_EXE_beacon-search"))
}

fn config() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("beacon.toml")
}

fn run(cmd: &mut Command) -> Output {
    cmd.output().expect("the binary runs")
}

/// The one line on stderr of a run that must fail on `text`, written as `bad.toml`.
fn error_of(dir: &Path, text: &str) -> String {
    let path = dir.join("bad.toml");
    std::fs::write(&path, text).unwrap();
    let out = run(binary().arg("check").arg(&path));
    assert!(!out.status.success(), "{text}");
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    // Without the folder, which differs between runs.
    stderr.replace(&format!("{}/", dir.display()), "")
}

#[test]
fn the_beacon_configuration_runs_end_to_end() {
    let tmp = tempfile::tempdir().unwrap();
    let out = run(binary()
        .arg("run")
        .arg(config())
        .arg("--out")
        .arg(tmp.path())
        .arg("--quiet"));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let dir = tmp.path().join("beacon");
    for file in [
        "episodes.jsonl",
        "summary.csv",
        "summary.json",
        "summary.md",
        "experiment.json",
    ] {
        assert!(dir.join(file).is_file(), "{file} is written");
    }
    let episodes = std::fs::read_to_string(dir.join("episodes.jsonl")).unwrap();
    assert_eq!(episodes.lines().count(), 8, "4 episodes of each policy");
    let summary = std::fs::read_to_string(dir.join("summary.csv")).unwrap();
    let policies: Vec<&str> = summary
        .lines()
        .skip(1)
        .map(|row| row.split(',').nth(1).unwrap())
        .collect();
    assert_eq!(policies, ["blmpc", "toward-map"], "{summary}");
    // The resolved configuration records the outside models by name, every key written out.
    let resolved = std::fs::read_to_string(dir.join("experiment.json")).unwrap();
    for needle in [
        "\"model\": \"beacon\"",
        "\"model\": \"noisy-poisson\"",
        "\"false_alarm_rate\": 0.05",
        "\"term\": \"near-map\"",
    ] {
        assert!(resolved.contains(needle), "{needle} in {resolved}");
    }
}

#[test]
fn check_lists_the_outside_entries_beside_the_standard_ones() {
    let out = run(binary().args(["check", "--list"]));
    assert!(out.status.success());
    let listing = String::from_utf8(out.stdout).unwrap();
    for name in [
        "beacon:",
        "plume (default):",
        "noisy-poisson:",
        "near-map:",
        "information:",
        "toward-map:",
        "blmpc:",
    ] {
        assert!(listing.contains(name), "{name} in {listing}");
    }
}

/// Bad keys in this crate's tables and in the built-in ones read the same: file, line,
/// TOML path, value, and what is wrong.
#[test]
fn bad_keys_are_reported_like_built_in_ones() {
    let tmp = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(config()).unwrap();
    let plume = text.replace(
        "model = \"beacon\"\nstrength = 2.0\nrange = 3.0",
        "model = \"plume\"\ndiffusivity = 1.0\nlifetime = 2500.0",
    );
    // A value out of range: the outside field and the built-in plume.
    assert_eq!(
        error_of(tmp.path(), &text.replace("range = 3.0", "range = -3.0")),
        "seek: error: bad.toml:17: scenario.field.range = -3.0: must be > 0, got -3\n"
    );
    assert_eq!(
        error_of(
            tmp.path(),
            &plume.replace("lifetime = 2500.0", "lifetime = -3.0")
        ),
        "seek: error: bad.toml:17: scenario.field.lifetime = -3.0: must be > 0, got -3\n"
    );
    // An unknown key: the outside field and the built-in plume.
    let unknown = |e: &str, key: &str| {
        assert!(
            e.starts_with(&format!(
                "seek: error: bad.toml:17: scenario.field.{key} = 3.0: unknown field `{key}`"
            )),
            "{e}"
        );
    };
    unknown(
        &error_of(tmp.path(), &text.replace("range = 3.0", "rnage = 3.0")),
        "rnage",
    );
    unknown(
        &error_of(
            tmp.path(),
            &plume.replace("lifetime = 2500.0", "lifetme = 3.0"),
        ),
        "lifetme",
    );
    // The outside term and the built-in terminal term, in the list of terms.
    assert_eq!(
        error_of(tmp.path(), &text.replace("weight = 0.01", "weight = -1.0")),
        "seek: error: bad.toml:30: policies.blmpc.terms[2].weight = -1.0: must be finite and >= 0, got -1\n"
    );
    assert_eq!(
        error_of(tmp.path(), &text.replace("lambda = 0.8", "lambda = -1.0")),
        "seek: error: bad.toml:29: policies.blmpc.terms[1].lambda = -1.0: must be finite and >= 0, got -1\n"
    );
    // The outside policy and the built-in BLMPC.
    assert_eq!(
        error_of(tmp.path(), &text.replace("steps = 2", "steps = 20")),
        "seek: error: bad.toml:35: policies.toward-map.steps = 20: must be in [1, 10], got 20\n"
    );
    assert_eq!(
        error_of(
            tmp.path(),
            &text.replace("max_horizon = 12", "max_horizon = 0")
        ),
        "seek: error: bad.toml:26: policies.blmpc.max_horizon = 0: must be in [1, 200], got 0\n"
    );
    // The sensor, and an unknown model name, which lists what is registered.
    assert_eq!(
        error_of(
            tmp.path(),
            &text.replace("false_alarm_rate = 0.05", "false_alarm_rate = -0.05")
        ),
        "seek: error: bad.toml:22: scenario.sensor.false_alarm_rate = -0.05: must be finite and >= 0, got -0.05\n"
    );
    let e = error_of(
        tmp.path(),
        &text.replace("model = \"beacon\"", "model = \"becaon\""),
    );
    assert!(
        e.starts_with("seek: error: bad.toml:15: scenario.field.model = \"becaon\": unknown field model \"becaon\"; known: plume ("),
        "{e}"
    );
    assert!(e.contains("beacon (a radio beacon"), "{e}");
}
