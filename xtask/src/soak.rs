//! `cargo xtask soak`: the property tests at depth (`docs/reliability.md`, "Property tests
//! at depth"). Every test target that holds a property test (a `proptest!` block in a
//! crate's `src/` or `tests/*.rs`, found by reading the files, so a new one is included)
//! runs with `PROPTEST_CASES` cases per property test, first at the tests' own fixed seeds,
//! then at more seeds (`PROPTEST_RNG_SEED`): given ones, or fresh ones drawn from the clock
//! and printed, so that a failure replays with `--seeds`. Proptest saves a failing case it
//! has shrunk in the test's `.proptest-regressions` file, which is committed with the fix.
//!
//! Each run is one `cargo test --workspace` over the targets that hold property tests: the
//! whole workspace, so that features unify as in every other build of the workspace and the
//! dependencies already built are reused (a `--package` build resolves features for that
//! package alone and rebuilds the dependencies whose features differ).

use std::collections::BTreeMap;
use std::fs;
use std::path::Path;
use std::process::Command;
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use anyhow::{Context, Result, bail, ensure};

use crate::Workspace;

/// Cases per property test by default: ten times the largest default case count of the
/// workspace's property tests (400, `fast_solver_matches_the_exhaustive_tree`) is 4000; the
/// issue that introduced this command asked for 3000, more than ten times every other one.
const DEFAULT_CASES: u32 = 3000;

/// Seeds drawn at random by default, besides the tests' fixed ones.
const DEFAULT_RANDOM: usize = 3;

const USAGE: &str =
    "usage: cargo xtask soak [--cases N] [--seeds S,S,...] [--random K] [--no-fixed] [--debug]";

/// Options of `cargo xtask soak`.
#[derive(Debug)]
struct Options {
    cases: u32,
    seeds: Vec<u64>,
    random: usize,
    /// Whether to run at the tests' own fixed seeds first (CI's everyday test run already
    /// does, at the default case counts).
    fixed: bool,
    release: bool,
}

fn parse(flags: &[String]) -> Result<Options> {
    let mut o = Options {
        cases: DEFAULT_CASES,
        seeds: Vec::new(),
        random: DEFAULT_RANDOM,
        fixed: true,
        release: true,
    };
    let mut it = flags.iter();
    while let Some(flag) = it.next() {
        let mut value = |name: &str| {
            it.next()
                .with_context(|| format!("{name} needs a value; {USAGE}"))
        };
        match flag.as_str() {
            "--cases" => {
                let v = value("--cases")?;
                o.cases =
                    v.parse().ok().filter(|&n| n > 0).with_context(|| {
                        format!("--cases must be a positive integer, got {v:?}")
                    })?;
            }
            "--seeds" => {
                let v = value("--seeds")?;
                o.seeds = v
                    .split(',')
                    .map(|s| {
                        s.trim()
                            .parse()
                            .with_context(|| format!("--seeds must be integers, got {s:?}"))
                    })
                    .collect::<Result<_>>()?;
            }
            "--random" => {
                let v = value("--random")?;
                o.random = v
                    .parse()
                    .with_context(|| format!("--random must be an integer, got {v:?}"))?;
            }
            "--debug" => o.release = false,
            "--no-fixed" => o.fixed = false,
            other => bail!("unknown flag {other:?}; {USAGE}"),
        }
    }
    Ok(o)
}

/// Seeds from the clock, mixed (splitmix64) so that consecutive ones differ in every bit.
fn random_seeds(n: usize) -> Vec<u64> {
    let nanos = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64);
    (1..=n as u64)
        .map(|i| {
            let mut z = nanos.wrapping_add(i.wrapping_mul(0x9e37_79b9_7f4a_7c15));
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^ (z >> 31)
        })
        .collect()
}

/// Whether a source file holds a property test.
fn has_property_tests(path: &Path) -> Result<bool> {
    let text = fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    // A `proptest!` block, or a runner built by hand (a test that caps its own case count).
    Ok(text.contains("proptest! {")
        || text.contains("proptest!{")
        || text.contains("TestRunner::new("))
}

/// `.rs` files under `dir`, recursively, in sorted order.
fn rust_files(dir: &Path) -> Result<Vec<std::path::PathBuf>> {
    let mut out = Vec::new();
    if !dir.is_dir() {
        return Ok(out);
    }
    let mut entries: Vec<_> = fs::read_dir(dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .collect::<std::io::Result<_>>()?;
    entries.sort_by_key(std::fs::DirEntry::path);
    for e in entries {
        let path = e.path();
        if path.is_dir() {
            out.extend(rust_files(&path)?);
        } else if path.extension().is_some_and(|x| x == "rs") {
            out.push(path);
        }
    }
    Ok(out)
}

/// Per package (a folder of `crates/`, named as its package), the `cargo test` target flags
/// of its property tests: `--lib` for a `proptest!` anywhere in `src/`, `--test NAME` for
/// one in `tests/NAME.rs`.
fn property_test_targets(root: &Path) -> Result<BTreeMap<String, Vec<String>>> {
    let mut targets = BTreeMap::new();
    let crates = root.join("crates");
    let mut dirs: Vec<_> = fs::read_dir(&crates)
        .with_context(|| format!("reading {}", crates.display()))?
        .collect::<std::io::Result<_>>()?;
    dirs.sort_by_key(std::fs::DirEntry::path);
    for d in dirs {
        let dir = d.path();
        let Some(package) = dir.file_name().and_then(|n| n.to_str()).map(String::from) else {
            continue;
        };
        let mut flags = Vec::new();
        let mut lib = false;
        for f in rust_files(&dir.join("src"))? {
            lib |= has_property_tests(&f)?;
        }
        if lib {
            flags.push("--lib".to_string());
        }
        let tests = dir.join("tests");
        if tests.is_dir() {
            let mut files: Vec<_> = fs::read_dir(&tests)?
                .collect::<std::io::Result<Vec<_>>>()?
                .into_iter()
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "rs"))
                .collect();
            files.sort();
            for f in files {
                if has_property_tests(&f)? {
                    let name = f
                        .file_stem()
                        .and_then(|s| s.to_str())
                        .context("test name")?;
                    flags.extend(["--test".to_string(), name.to_string()]);
                }
            }
        }
        if !flags.is_empty() {
            targets.insert(package, flags);
        }
    }
    ensure!(
        !targets.is_empty(),
        "no property tests found under {}",
        crates.display()
    );
    Ok(targets)
}

/// The `cargo test` target flags of every property test of the workspace, without repeats
/// (`--lib` runs the unit tests of every library, `--test NAME` a test file of that name in
/// any crate).
fn workspace_target_flags(targets: &BTreeMap<String, Vec<String>>) -> Vec<String> {
    let mut lib = false;
    let mut tests = std::collections::BTreeSet::new();
    for flags in targets.values() {
        let mut it = flags.iter();
        while let Some(f) = it.next() {
            match f.as_str() {
                "--lib" => lib = true,
                "--test" => {
                    tests.insert(it.next().expect("--test has a name").clone());
                }
                _ => {}
            }
        }
    }
    let mut out = Vec::new();
    if lib {
        out.push("--lib".to_string());
    }
    for t in tests {
        out.extend(["--test".to_string(), t]);
    }
    out
}

/// Runs the soak with `flags`.
pub(crate) fn soak(ws: &Workspace, flags: &[String]) -> Result<()> {
    let mut o = parse(flags)?;
    o.seeds.extend(random_seeds(o.random));
    let runs: Vec<Option<u64>> = o
        .fixed
        .then_some(None)
        .into_iter()
        .chain(o.seeds.iter().copied().map(Some))
        .collect();
    ensure!(
        !runs.is_empty(),
        "--no-fixed with no seeds leaves nothing to run; {USAGE}"
    );
    let targets = property_test_targets(&ws.root)?;
    let target_flags = workspace_target_flags(&targets);
    eprintln!(
        "soak: property tests in {}",
        targets.keys().cloned().collect::<Vec<_>>().join(", ")
    );
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let mut failed = Vec::new();
    let start = Instant::now();
    for seed in &runs {
        let label = seed.map_or_else(
            || "the tests' fixed seeds".to_string(),
            |s| format!("PROPTEST_RNG_SEED={s}"),
        );
        eprintln!(
            "soak: PROPTEST_CASES={} with {label}: cargo test --workspace {}",
            o.cases,
            target_flags.join(" ")
        );
        let mut cmd = Command::new(&cargo);
        cmd.current_dir(&ws.root)
            .args([
                "test",
                "--workspace",
                "--locked",
                "--no-fail-fast",
                "--quiet",
            ])
            .args(&target_flags)
            .env("PROPTEST_CASES", o.cases.to_string());
        if o.release {
            cmd.arg("--release");
        }
        if let Some(s) = seed {
            cmd.env("PROPTEST_RNG_SEED", s.to_string());
        }
        let t = Instant::now();
        let status = cmd.status().context("running cargo test")?;
        eprintln!(
            "soak: {label}: {} in {:.0} s",
            if status.success() { "passed" } else { "FAILED" },
            t.elapsed().as_secs_f64()
        );
        if !status.success() {
            failed.push(label);
        }
    }
    ensure!(
        failed.is_empty(),
        "property tests failed at {} cases with {} (replay a seed with `cargo xtask soak \
         --cases {} --seeds S --random 0 --no-fixed`)",
        o.cases,
        failed.join(", "),
        o.cases
    );
    eprintln!(
        "soak: {} runs of {} cases per property test passed in {:.0} s",
        runs.len(),
        o.cases,
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flags(s: &str) -> Vec<String> {
        s.split_whitespace().map(String::from).collect()
    }

    #[test]
    fn flags_parse_and_bad_values_name_the_flag() {
        let o = parse(&flags(
            "--cases 640 --seeds 1,22 --random 0 --no-fixed --debug",
        ))
        .unwrap();
        assert_eq!(
            (o.cases, o.seeds.as_slice(), o.random, o.fixed, o.release),
            (640, &[1, 22][..], 0, false, false)
        );
        let o = parse(&[]).unwrap();
        assert_eq!(
            (o.cases, o.random, o.fixed, o.release),
            (3000, 3, true, true)
        );
        for (bad, named) in [
            ("--cases 0", "--cases"),
            ("--cases x", "--cases"),
            ("--seeds 1,a", "--seeds"),
            ("--random", "--random"),
            ("--fast", "--fast"),
        ] {
            let e = parse(&flags(bad)).unwrap_err().to_string();
            assert!(e.contains(named), "{bad}: {e}");
        }
    }

    #[test]
    fn the_workspace_property_tests_are_found() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
        let targets = property_test_targets(root).unwrap();
        let bayes = &targets["seek-bayes"];
        assert!(
            bayes.windows(2).any(|w| w == ["--test", "consistency"]),
            "{bayes:?}"
        );
        assert!(targets["seek-plan"].contains(&"--lib".to_string()));
        assert!(!targets.contains_key("seek-core"), "{targets:?}");
        let flags = workspace_target_flags(&targets);
        assert_eq!(flags.iter().filter(|f| *f == "--lib").count(), 1);
        assert!(
            flags.windows(2).any(|w| w == ["--test", "lookahead"]),
            "{flags:?}"
        );
    }

    #[test]
    fn random_seeds_differ() {
        let s = random_seeds(3);
        assert_eq!(s.len(), 3);
        assert!(s[0] != s[1] && s[1] != s[2] && s[0] != s[2]);
    }
}
