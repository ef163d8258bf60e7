//! The `seek` binary end to end: runs, threads and shards, a killed run resumed, and
//! configuration errors.
//!
//! These tests live in the runner crate (not in the workspace's `tests/` package) because
//! only here does Cargo build the binary for the tests and hand over its path
//! (`CARGO_BIN_EXE_seek`): a test elsewhere would have to guess where a binary is and could
//! run a stale one.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

fn seek() -> Command {
    Command::new(env!("CARGO_BIN_EXE_seek"))
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn ok(cmd: &mut Command) -> Output {
    let out = cmd.output().expect("seek runs");
    assert!(
        out.status.success(),
        "{cmd:?} failed: {}\n{}",
        String::from_utf8_lossy(&out.stderr),
        String::from_utf8_lossy(&out.stdout)
    );
    out
}

fn fails(cmd: &mut Command) -> String {
    let out = cmd.output().expect("seek runs");
    assert!(!out.status.success(), "{cmd:?} should fail");
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(
        stderr.trim_end().lines().count(),
        1,
        "one line on stderr: {stderr}"
    );
    stderr
}

/// The lines of an `episodes.jsonl` without their `wall_us`, byte for byte otherwise.
fn lines(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| {
            let at = l.find("\"wall_us\":").expect("a wall_us field");
            let end = at + l[at..].find(',').expect("wall_us is not last");
            format!("{}{}", &l[..at], &l[end + 1..])
        })
        .collect()
}

/// The records of an `episodes.jsonl`, each without `wall_us`, in file order.
fn records(path: &Path) -> Vec<Value> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| {
            let mut v: Value = serde_json::from_str(l).unwrap();
            v.as_object_mut().unwrap().remove("wall_us").unwrap();
            v
        })
        .collect()
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// A small experiment over two scenarios and two policies.
const SMALL: &str = r#"
name = "small"
episodes = 6
seed = 11

[scenario]
grid = [15, 15]
source = "uniform"
start = "uniform"
min_start_distance = 5.0
max_time = 1500.0

[scenario.sensor]
model = "poisson"
dt = 5.0

# The exact solver's time per window has a heavy tail; a node limit keeps tests quick.
[policies.first]
kind = "blmpc"
alpha = 0.5
solver = "bounded"
node_limit = 20000

[policies.second]
kind = "expected-rate"

[sweep]
"scenario.field.wind" = [[0.0, 0.0], [0.0, 1.0]]
"#;

#[test]
fn the_tiny_config_runs_end_to_end() {
    let out = tempfile::tempdir().unwrap();
    let config = repo().join("configs/tiny.toml");
    let o = ok(seek().arg("run").arg(&config).arg("--out").arg(out.path()));
    let stdout = String::from_utf8(o.stdout).unwrap();
    let dir = out.path().join("tiny");
    assert!(
        stdout.contains(&format!("results: {}", dir.display())),
        "{stdout}"
    );
    for f in [
        "episodes.jsonl",
        "summary.csv",
        "summary.json",
        "summary.md",
        "experiment.json",
    ] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    let recs = records(&dir.join("episodes.jsonl"));
    assert_eq!(
        recs.len(),
        2 * 2 * 4,
        "2 scenarios x 2 policies x 4 episodes"
    );
    for key in [
        "scenario",
        "policy",
        "episode",
        "seed",
        "trajectory_length",
        "moves",
        "measurements",
        "search_time",
        "found",
        "final_entropy",
    ] {
        assert!(recs[0].get(key).is_some(), "{key}");
    }
    let csv = std::fs::read_to_string(dir.join("summary.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for col in [
        "scenario",
        "policy",
        "episodes",
        "found_rate",
        "trajectory_length_mean",
        "trajectory_length_ci95",
        "measurements_mean",
        "measurements_ci95",
        "search_time_mean",
        "search_time_ci95",
    ] {
        assert!(header.contains(&col), "{col} in {header:?}");
    }
    let rate = header.iter().position(|c| *c == "found_rate").unwrap();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 4);
    for row in &rows {
        let f: f64 = row[rate].parse().unwrap();
        assert!((0.0..=1.0).contains(&f));
    }
    // --quiet prints only where the results are; a second run needs --resume.
    let again = fails(seek().arg("run").arg(&config).arg("--out").arg(out.path()));
    assert!(again.contains("--resume"), "{again}");
    let o = ok(seek()
        .arg("run")
        .arg(&config)
        .arg("--out")
        .arg(out.path())
        .args(["--resume", "--quiet"]));
    assert_eq!(
        String::from_utf8(o.stdout).unwrap().trim(),
        format!("results: {}", dir.display())
    );
}

#[test]
fn threads_and_shards_give_the_same_episodes() {
    let tmp = tempfile::tempdir().unwrap();
    let config = write(tmp.path(), "small.toml", SMALL);
    let one = tmp.path().join("one");
    let four = tmp.path().join("four");
    let sharded = tmp.path().join("sharded");
    ok(seek()
        .arg("run")
        .arg(&config)
        .arg("--out")
        .arg(&one)
        .args(["--threads", "1", "--quiet"]));
    ok(seek()
        .arg("run")
        .arg(&config)
        .arg("--out")
        .arg(&four)
        .args(["--threads", "4", "--quiet"]));
    // Three shards as three processes at once, as a job array would run them.
    let children: Vec<_> = (1..=3)
        .map(|k| {
            seek()
                .arg("run")
                .arg(&config)
                .arg("--out")
                .arg(&sharded)
                .args(["--shard", &format!("{k}/3"), "--threads", "1", "--quiet"])
                .stdout(Stdio::null())
                .spawn()
                .unwrap()
        })
        .collect();
    for mut c in children {
        assert!(c.wait().unwrap().success());
    }
    let shard_dir = sharded.join("small/shards");
    let mut shard_lines = 0;
    for k in 1..=3 {
        let n = records(&shard_dir.join(format!("{k}-of-3/episodes.jsonl"))).len();
        assert!(n > 0);
        shard_lines += n;
    }
    assert_eq!(shard_lines, 2 * 2 * 6);
    // Merging before every shard is there fails and says what is missing.
    let partial = tmp.path().join("partial");
    let e = fails(
        seek()
            .arg("merge")
            .arg(shard_dir.join("1-of-3"))
            .arg(shard_dir.join("3-of-3"))
            .arg("--out")
            .arg(&partial),
    );
    assert!(e.contains("missing"), "{e}");
    ok(seek()
        .arg("merge")
        .arg(sharded.join("small"))
        .arg("--quiet"));

    let a = records(&one.join("small/episodes.jsonl"));
    assert_eq!(a.len(), 24);
    let text = lines(&one.join("small/episodes.jsonl"));
    assert_eq!(text, lines(&four.join("small/episodes.jsonl")));
    assert_eq!(text, lines(&sharded.join("small/episodes.jsonl")));
    // Canonical order: scenario, policy, episode.
    let keys: Vec<(String, String, u64)> = a
        .iter()
        .map(|r| {
            (
                r["scenario"].as_str().unwrap().to_owned(),
                r["policy"].as_str().unwrap().to_owned(),
                r["episode"].as_u64().unwrap(),
            )
        })
        .collect();
    assert_eq!(keys[0], ("wind=[0,0]".into(), "first".into(), 0));
    assert_eq!(keys[6], ("wind=[0,0]".into(), "second".into(), 0));
    assert_eq!(keys[23], ("wind=[0,1]".into(), "second".into(), 5));
    for f in ["summary.csv", "summary.json", "summary.md"] {
        let x = std::fs::read(one.join("small").join(f)).unwrap();
        assert_eq!(x, std::fs::read(four.join("small").join(f)).unwrap(), "{f}");
        assert_eq!(
            x,
            std::fs::read(sharded.join("small").join(f)).unwrap(),
            "{f}"
        );
    }
}

/// A run killed with SIGKILL mid-way and resumed has every episode exactly once, and the
/// same results and summaries as a run that was never interrupted.
#[test]
fn a_killed_run_resumes_where_it_stopped() {
    let tmp = tempfile::tempdir().unwrap();
    let mut episodes = 40u64;
    loop {
        let text = SMALL
            .replace("episodes = 6", &format!("episodes = {episodes}"))
            .replace("grid = [15, 15]", "grid = [25, 25]");
        let config = write(tmp.path(), "slow.toml", &text);
        let killed = tmp.path().join(format!("killed-{episodes}"));
        let log = killed.join("small/episodes.jsonl");
        let mut child = seek()
            .arg("run")
            .arg(&config)
            .arg("--out")
            .arg(&killed)
            .args(["--threads", "1", "--quiet"])
            .stdout(Stdio::null())
            .spawn()
            .unwrap();
        let total = (4 * episodes) as usize;
        let started = Instant::now();
        let finished = loop {
            if let Some(status) = child.try_wait().unwrap() {
                break Some(status);
            }
            let seen = std::fs::read_to_string(&log)
                .map(|t| t.lines().count())
                .unwrap_or(0);
            if seen >= 5 {
                child.kill().unwrap(); // SIGKILL on Unix
                child.wait().unwrap();
                break None;
            }
            assert!(
                started.elapsed() < Duration::from_secs(120),
                "no episode finished"
            );
            std::thread::sleep(Duration::from_millis(2));
        };
        if let Some(status) = finished {
            // The run ended before it could be killed: try a longer one.
            assert!(status.success(), "the run failed: {status}");
            assert!(episodes < 10_000, "cannot catch the run in flight");
            episodes *= 4;
            continue;
        }
        let left = std::fs::read_to_string(&log).unwrap().lines().count();
        assert!(left >= 5 && left < total, "{left} of {total}");
        // As if the kill had come in the middle of a write.
        let mut torn = std::fs::OpenOptions::new().append(true).open(&log).unwrap();
        std::io::Write::write_all(&mut torn, b"{\"scenario\":\"wind=[0,0]\",\"pol").unwrap();
        drop(torn);

        ok(seek()
            .arg("run")
            .arg(&config)
            .arg("--out")
            .arg(&killed)
            .args(["--resume", "--quiet"]));
        let whole = tmp.path().join(format!("whole-{episodes}"));
        ok(seek()
            .arg("run")
            .arg(&config)
            .arg("--out")
            .arg(&whole)
            .args(["--quiet"]));
        let resumed = records(&log);
        assert_eq!(resumed.len(), total);
        let distinct: BTreeSet<String> = resumed
            .iter()
            .map(|r| format!("{} {} {}", r["scenario"], r["policy"], r["episode"]))
            .collect();
        assert_eq!(distinct.len(), total, "every episode exactly once");
        assert_eq!(lines(&log), lines(&whole.join("small/episodes.jsonl")));
        for f in ["summary.csv", "summary.json", "summary.md"] {
            assert_eq!(
                std::fs::read(killed.join("small").join(f)).unwrap(),
                std::fs::read(whole.join("small").join(f)).unwrap(),
                "{f}"
            );
        }
        break;
    }
}

#[test]
fn bad_configurations_fail_naming_the_key() {
    let tmp = tempfile::tempdir().unwrap();
    let cases = [
        (
            "unknown key",
            SMALL.replace("max_time = 1500.0", "max_time = 1500.0\nmax_tme = 3"),
            "scenario.max_tme",
        ),
        (
            "wrong type",
            SMALL.replace("episodes = 6", "episodes = \"six\""),
            "episodes",
        ),
        (
            "start outside the grid",
            SMALL.replace("start = \"uniform\"", "start = [15, 3]"),
            "scenario.start = [15, 3]",
        ),
        (
            "parameter out of range",
            SMALL.replace("alpha = 0.5", "alpha = 2"),
            "policies.first.alpha = 2",
        ),
        (
            "perseus without stages",
            std::fs::read_to_string(repo().join("configs/perseus-isotropic-19.toml"))
                .unwrap()
                .replace("stages = 150", "stages = 0"),
            "policies.perseus.stages = 0: must be in [1, 100000], got 0",
        ),
    ];
    for (what, text, key) in cases {
        let config = write(tmp.path(), "bad.toml", &text);
        let e = fails(seek().arg("run").arg(&config).arg("--out").arg(tmp.path()));
        assert!(e.contains(key), "{what}: {e}");
        assert!(e.contains("bad.toml:"), "{what}: the file and line: {e}");
    }
    // Nothing ran: validation comes before any episode.
    assert!(!tmp.path().join("small").exists());
    let e = fails(seek().args(["run", "no-such-file.toml"]));
    assert!(e.contains("no-such-file.toml"), "{e}");
    let config = write(tmp.path(), "good.toml", SMALL);
    let e = fails(seek().arg("run").arg(&config).args(["--shard", "0/3"]));
    assert!(e.contains("--shard"), "{e}");
}

#[test]
fn a_trace_replays_the_recorded_episode_and_plots() {
    let tmp = tempfile::tempdir().unwrap();
    let config = write(tmp.path(), "small.toml", SMALL);
    ok(seek()
        .arg("run")
        .arg(&config)
        .arg("--out")
        .arg(tmp.path())
        .arg("--quiet"));
    let recs = records(&tmp.path().join("small/episodes.jsonl"));
    let e = fails(
        seek()
            .arg("trace")
            .arg(&config)
            .args(["--policy", "first", "--episode", "2"]),
    );
    assert!(e.contains("--scenario"), "{e}");
    let mut files = Vec::new();
    for policy in ["first", "second"] {
        let file = tmp.path().join(format!("{policy}.json"));
        ok(seek()
            .arg("trace")
            .arg(&config)
            .args([
                "--policy",
                policy,
                "--episode",
                "2",
                "--scenario",
                "wind=[0,1]",
                "--snapshots",
                "5",
                "--out",
            ])
            .arg(&file));
        let trace: Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
        let mut result = trace["result"].clone();
        result.as_object_mut().unwrap().remove("wall_us");
        let recorded = recs
            .iter()
            .find(|r| r["scenario"] == "wind=[0,1]" && r["policy"] == policy && r["episode"] == 2)
            .unwrap();
        assert_eq!(&result, recorded, "the trace is the recorded episode");
        assert_eq!(trace["grid"], serde_json::json!([15, 15]));
        assert_eq!(trace["field"]["wind"], serde_json::json!([0.0, 1.0]));
        let path = trace["path"].as_array().unwrap();
        assert_eq!(
            path.len() as u64,
            recorded["trajectory_length"].as_u64().unwrap() + 1
        );
        assert_eq!(
            trace["measurements"].as_array().unwrap().len() as u64,
            recorded["measurements"].as_u64().unwrap()
        );
        let events = trace["events"].as_array().unwrap();
        assert!(events.iter().any(|e| e["event"] == "posterior"));
        assert!(events.iter().any(|e| e["event"] == "plan"));
        files.push(file);
    }
    let prefix = tmp.path().join("figure");
    ok(seek()
        .arg("plot")
        .args(&files)
        .arg("--out")
        .arg(&prefix)
        .args([
            "--color", "red", "--color", "#00aa00", "--label", "first", "--label", "second",
        ]));
    let png = std::fs::read(prefix.with_extension("png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let svg = std::fs::read_to_string(prefix.with_extension("svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("x (cells)") && svg.contains("second"));
    // The same figure again, byte for byte.
    let again = tmp.path().join("again");
    ok(seek()
        .arg("plot")
        .args(&files)
        .arg("--out")
        .arg(&again)
        .args([
            "--color", "red", "--color", "#00aa00", "--label", "first", "--label", "second",
        ]));
    assert_eq!(png, std::fs::read(again.with_extension("png")).unwrap());
    let e = fails(seek().arg("plot").arg(&files[0]).args(["--color", "mauve"]));
    assert!(e.contains("mauve"), "{e}");
}

#[test]
fn two_runs_on_one_folder_refuse_each_other_and_a_killed_holder_is_taken_over() {
    let tmp = tempfile::tempdir().unwrap();
    let text = SMALL
        .replace("episodes = 6", "episodes = 5000")
        .replace("grid = [15, 15]", "grid = [25, 25]");
    let config = write(tmp.path(), "long.toml", &text);
    let out = tmp.path().join("out");
    let mut first = seek()
        .arg("run")
        .arg(&config)
        .arg("--out")
        .arg(&out)
        .args(["--threads", "1", "--quiet"])
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    // The first run holds the lock once it has written its name into the lock file; the
    // merge below reads the folder as a run folder, so wait for its `episodes.jsonl` too
    // (in a release build the check used to come between the two and the merge failed on
    // the folder, not on the lock).
    let lock = out.join("small/.lock");
    let first_records = out.join("small/episodes.jsonl");
    let started = Instant::now();
    while !(std::fs::read_to_string(&lock).is_ok_and(|t| t.contains("seek run, process"))
        && first_records.exists())
    {
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "the first run never took the lock"
        );
        assert!(
            first.try_wait().unwrap().is_none(),
            "the first run ended early"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    let refused = fails(
        seek()
            .arg("run")
            .arg(&config)
            .arg("--out")
            .arg(&out)
            .args(["--resume", "--quiet"]),
    );
    assert!(
        refused.contains("small is in use by seek run, process ")
            && refused.contains(&first.id().to_string())
            && refused.contains("use another --out"),
        "{refused}"
    );
    // A merge into the same folder is refused as well.
    let refused = fails(
        seek()
            .arg("merge")
            .arg(out.join("small"))
            .arg("--out")
            .arg(&out)
            .args(["--partial", "--quiet"]),
    );
    assert!(refused.contains("is in use by seek run"), "{refused}");
    assert!(first.try_wait().unwrap().is_none(), "the first run goes on");
    first.kill().unwrap(); // SIGKILL: the holder dies with the lock file in place
    first.wait().unwrap();
    assert!(
        std::fs::read_to_string(&lock)
            .unwrap()
            .contains("seek run, process")
    );
    // The next run sees the lock is stale, says so, takes it and finishes the run.
    let text = text.replace("episodes = 5000", "episodes = 2");
    let config = write(tmp.path(), "long.toml", &text);
    let _ = std::fs::remove_file(out.join("small/episodes.jsonl"));
    let done = ok(seek()
        .arg("run")
        .arg(&config)
        .arg("--out")
        .arg(&out)
        .args(["--quiet"]));
    let note = String::from_utf8_lossy(&done.stderr);
    assert!(
        note.contains("was left locked by a run that did not finish")
            && note.contains(&format!("process {}", first.id())),
        "{note}"
    );
    assert_eq!(records(&out.join("small/episodes.jsonl")).len(), 8);
    assert_eq!(
        std::fs::read_to_string(&lock).unwrap(),
        "",
        "released cleanly"
    );
}

#[test]
fn io_errors_name_the_path_once() {
    let tmp = tempfile::tempdir().unwrap();
    let config = write(tmp.path(), "small.toml", SMALL);
    let file = write(tmp.path(), "a-file", "");
    let message = fails(
        seek()
            .arg("run")
            .arg(&config)
            .arg("--out")
            .arg(file.join("below"))
            .arg("--quiet"),
    );
    assert!(message.contains("a-file/below/small"), "{message}");
    assert_eq!(
        message.matches("os error").count(),
        1,
        "the cause is said once: {message}"
    );
    let missing = tmp.path().join("missing.toml");
    let message = fails(seek().arg("check").arg(&missing));
    assert!(message.contains("missing.toml"), "{message}");
    assert_eq!(message.matches("os error").count(), 1, "{message}");
}

#[test]
fn misuse_and_damaged_run_folders_are_refused_with_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let config = write(tmp.path(), "small.toml", SMALL);
    // Command-line misuse: exit 2, one line.
    for args in [
        vec!["run"],
        vec!["run", "x.toml", "--threads", "0"],
        vec!["run", "x.toml", "--episodes", "many"],
        vec!["frobnicate"],
    ] {
        let out = seek().args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(stderr.trim_end().lines().count(), 1, "{args:?}: {stderr}");
    }
    let out = tmp.path().join("out");
    let run = |extra: &[&str]| {
        let mut c = seek();
        c.arg("run")
            .arg(&config)
            .arg("--out")
            .arg(&out)
            .args(["--quiet", "--episodes", "2"])
            .args(extra);
        c
    };
    ok(&mut run(&[]));
    let log = out.join("small/episodes.jsonl");
    let before = std::fs::read(&log).unwrap();
    // Results already there: refused without --resume, and left as they were.
    let e = fails(&mut run(&[]));
    assert!(e.contains("already holds 8 episodes: pass --resume"), "{e}");
    // Another configuration's results: refused, naming where they differ.
    let e = fails(&mut run(&["--resume", "--seed", "12"]));
    assert!(
        e.contains("holds results of another configuration") && e.contains("seed"),
        "{e}"
    );
    assert_eq!(std::fs::read(&log).unwrap(), before);
    // A damaged line that is not the last: refused, naming the file and the line.
    let text = String::from_utf8(before.clone()).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    lines[2] = "{\"scenario\": garbage";
    std::fs::write(&log, lines.join("\n") + "\n").unwrap();
    let e = fails(&mut run(&["--resume"]));
    assert!(e.contains("episodes.jsonl:3: not an episode record"), "{e}");
}

/// A small isotropic search for `perseus`: 7 x 7, the isotropic-19 case's plume and sensor.
const PERSEUS: &str = r#"
name = "perseus"
episodes = 12
seed = 5

[scenario]
grid = [7, 7]
start = "center"
source = "posterior"
initial_measurement = "positive"
stay = false
connectivity = 4
move_time = 1.0
max_steps = 200
detection = 1.0

[scenario.field]
model = "plume"
release_rate = 1.0
lifetime = 1.0
diffusivity = 1.0
wind = [0.0, 0.0]
sensor_size = 0.5

[scenario.sensor]
model = "truncated"
dt = 1.0
categories = 3

[policies.perseus]
kind = "perseus"
first_measurement = "positive"
episodes = 40
stages = 60
"#;

#[test]
fn perseus_runs_from_toml_the_same_on_one_and_four_threads() {
    let tmp = tempfile::tempdir().unwrap();
    let config = write(tmp.path(), "perseus.toml", PERSEUS);
    let runs: Vec<Vec<String>> = ["1", "4"]
        .iter()
        .map(|threads| {
            let out = tmp.path().join(format!("t{threads}"));
            ok(seek().arg("run").arg(&config).arg("--out").arg(&out).args([
                "--threads",
                threads,
                "--quiet",
            ]));
            lines(&out.join("perseus").join("episodes.jsonl"))
        })
        .collect();
    assert_eq!(runs[0].len(), 12);
    assert_eq!(runs[0], runs[1]);
    // A start drawn per episode is refused: the solve is for one start.
    let uniform = write(
        tmp.path(),
        "uniform.toml",
        &PERSEUS.replace("start = \"center\"", "start = \"uniform\""),
    );
    let e = fails(
        seek()
            .arg("run")
            .arg(&uniform)
            .arg("--out")
            .arg(tmp.path().join("u"))
            .args(["--threads", "1", "--quiet"]),
    );
    assert!(e.contains("one start per policy"), "{e}");
}
