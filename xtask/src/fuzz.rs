//! `cargo xtask fuzz [--time SECONDS] [--target NAME]...`: runs the libFuzzer targets of
//! `fuzz/` (each a harness of `seek-fuzz`) for a while each and reports, per target, the
//! inputs tried and whether one crashed.
//!
//! cargo-fuzz is installed from the registry when absent. The targets need the compiler's
//! sanitizer-coverage flags, which a stable toolchain accepts when `RUSTC_BOOTSTRAP=1` is
//! set (as cargo-fuzz does with `--sanitizer none`); nothing else about the build changes.
//! A crashing input is kept by libFuzzer in `fuzz/artifacts/TARGET/`; once fixed, copy it to
//! `fuzz/regressions/TARGET/`, where `cargo test` replays it (seek-fuzz's replay test).

use std::process::Command;
use std::time::Instant;

use anyhow::{Context, Result, bail, ensure};

use crate::Workspace;

/// The targets, in the order they run.
const TARGETS: [&str; 6] = [
    "configuration",
    "structured_configuration",
    "trace",
    "movie",
    "episodes",
    "posterior_update",
];

/// The version of cargo-fuzz installed when none is found.
const CARGO_FUZZ: &str = "0.13.2";

/// One target's run.
struct Report {
    target: &'static str,
    inputs: Option<u64>,
    seconds: f64,
    crashed: bool,
}

fn cargo() -> std::ffi::OsString {
    std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into())
}

fn ensure_cargo_fuzz() -> Result<()> {
    let present = Command::new(cargo())
        .args(["fuzz", "--version"])
        .output()
        .is_ok_and(|o| o.status.success());
    if present {
        return Ok(());
    }
    eprintln!("installing cargo-fuzz {CARGO_FUZZ} ...");
    let status = Command::new(cargo())
        .args(["install", "--locked", "--version", CARGO_FUZZ, "cargo-fuzz"])
        .status()
        .context("running cargo install")?;
    ensure!(status.success(), "cargo install cargo-fuzz failed");
    Ok(())
}

/// Parses `--time SECONDS` and `--target NAME` (repeatable).
fn parse(args: &[String]) -> Result<(u64, Vec<&'static str>)> {
    let mut seconds = 60;
    let mut targets = Vec::new();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--time" => {
                let v = it.next().context("--time needs a number of seconds")?;
                seconds = v
                    .parse()
                    .ok()
                    .filter(|&s| s >= 1)
                    .with_context(|| format!("--time must be a whole number >= 1, got {v}"))?;
            }
            "--target" => {
                let v = it.next().context("--target needs a name")?;
                let t = TARGETS.iter().find(|t| **t == v).with_context(|| {
                    format!("unknown target {v}; targets: {}", TARGETS.join(", "))
                })?;
                targets.push(*t);
            }
            other => bail!(
                "unknown flag {other:?}; usage: cargo xtask fuzz [--time SECONDS] [--target NAME]..."
            ),
        }
    }
    if targets.is_empty() {
        targets = TARGETS.to_vec();
    }
    Ok((seconds, targets))
}

/// The number in a libFuzzer line `stat::number_of_executed_units: N`.
fn executed_units(stderr: &str) -> Option<u64> {
    stderr
        .lines()
        .find_map(|l| l.strip_prefix("stat::number_of_executed_units:"))
        .and_then(|n| n.trim().parse().ok())
}

/// Runs the fuzzers.
pub(crate) fn fuzz(ws: &Workspace, args: &[String]) -> Result<()> {
    let (seconds, targets) = parse(args)?;
    ensure_cargo_fuzz()?;
    let dir = ws.root.join("fuzz");
    let mut reports = Vec::new();
    for target in targets {
        eprintln!("fuzzing {target} for {seconds} s ...");
        let clock = Instant::now();
        let out = Command::new(cargo())
            .current_dir(&dir)
            .env("RUSTC_BOOTSTRAP", "1")
            .args(["fuzz", "run", "--sanitizer", "none", target, "--"])
            .arg(format!("-max_total_time={seconds}"))
            .args(["-print_final_stats=1", "-timeout=20", "-rss_limit_mb=4096"])
            .output()
            .context("running cargo fuzz")?;
        let stderr = String::from_utf8_lossy(&out.stderr);
        let crashed = !out.status.success();
        if crashed {
            eprintln!("{stderr}");
        }
        reports.push(Report {
            target,
            inputs: executed_units(&stderr),
            seconds: clock.elapsed().as_secs_f64(),
            crashed,
        });
    }
    println!("| target | inputs tried | seconds | crashes |");
    println!("|---|---:|---:|---:|");
    for r in &reports {
        println!(
            "| {} | {} | {:.0} | {} |",
            r.target,
            r.inputs.map_or("?".into(), |n| n.to_string()),
            r.seconds,
            u8::from(r.crashed)
        );
    }
    let crashed: Vec<&str> = reports
        .iter()
        .filter(|r| r.crashed)
        .map(|r| r.target)
        .collect();
    ensure!(
        crashed.is_empty(),
        "a fuzzer found a crash in {}: the input is in fuzz/artifacts/; fix it, then copy it to fuzz/regressions/",
        crashed.join(", ")
    );
    Ok(())
}
