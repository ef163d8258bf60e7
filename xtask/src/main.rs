//! Project automation: `cargo xtask reproduce` regenerates the paper's Table I and Fig. 1
//! (and the isotropic benchmark beside OTTO) under `docs/results/`; `--check` regenerates
//! them in a scratch folder and fails if the committed files differ (results are
//! deterministic: same config and seed, same numbers).
//!
//! ```text
//! cargo xtask table1 [--extended] [--check]   docs/results/table1{,-extended}.{md,csv}
//! cargo xtask figure1 [--check]               docs/results/figure1-*.{svg,png}, search-with-wind.gif
//! cargo xtask isotropic [--check]             docs/results/isotropic-steps.{md,csv}
//! cargo xtask reproduce [--check]             all three but the extended table
//! cargo xtask robustness [--quick] [--check]  docs/results/robustness{,-quick}.{md,csv}
//! cargo xtask source-term [--quick] [--check] docs/results/source-term{,-quick}.{md,csv}
//! cargo xtask teams [--quick] [--check]       docs/results/teams{,-quick}.{md,csv}, teams-*.{svg,png}
//! cargo xtask multi-source [--quick] [--check]
//!                                             docs/results/multi-source{,-quick}.{md,csv}
//! cargo xtask slurm-check                     docs/running-at-scale.md on a one-node Slurm
//! cargo xtask fuzz [--time S] [--target T]... the libFuzzer targets of fuzz/, S seconds each
//! cargo xtask portable [--cpu NAME] [--seek PATH]
//!                                             the same records under qemu-x86_64 -cpu NAME
//! cargo xtask package [--check]               every library crate packaged and built alone
//! cargo xtask soak [--cases N] [--seeds S,..] [--random K] [--debug]
//!                                             the property tests at depth
//! ```
//!
//! The simulations run in the release build of the `seek` binary, which xtask builds first.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, Result, bail, ensure};

mod fuzz;
mod isotropic;
mod multi_source;
mod package;
mod portable;
mod robustness;
#[cfg(unix)]
mod slurm;
mod soak;
mod source_term;
mod table1;
mod teams;

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

const USAGE: &str = "usage: cargo xtask <table1 [--extended] | figure1 | isotropic | reproduce | robustness [--quick] | source-term [--quick] | teams [--quick] | multi-source [--quick] | package> [--check]\n       cargo xtask slurm-check\n       cargo xtask fuzz [--time SECONDS] [--target NAME]...\n       cargo xtask portable [--check] [--cpu NAME] [--seek PATH]\n       cargo xtask soak [--cases N] [--seeds S,S,...] [--random K] [--debug]";

fn run() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(task) = args.first() else {
        bail!("{USAGE}")
    };
    let flags = &args[1..];
    if task == "fuzz" {
        return fuzz::fuzz(&Workspace::locate()?, flags);
    }
    if task == "slurm-check" {
        ensure!(flags.is_empty(), "slurm-check takes no flags; {USAGE}");
        return slurm_check(&Workspace::locate()?);
    }
    if task == "portable" {
        return portable_cli(flags);
    }
    if task == "soak" {
        return soak::soak(&Workspace::locate()?, flags);
    }
    let check = flags.iter().any(|f| f == "--check");
    let extended = flags.iter().any(|f| f == "--extended");
    let quick = flags.iter().any(|f| f == "--quick");
    ensure!(
        !quick
            || matches!(
                task.as_str(),
                "robustness" | "source-term" | "teams" | "multi-source"
            ),
        "--quick is for robustness, source-term, teams and multi-source; {USAGE}"
    );
    if let Some(bad) = flags
        .iter()
        .find(|f| !matches!(f.as_str(), "--check" | "--extended" | "--quick"))
    {
        bail!("unknown flag {bad:?}; {USAGE}");
    }
    let ws = Workspace::locate()?;
    if task == "package" {
        ensure!(!extended, "--extended is for table1");
        return package::package(&ws, check);
    }
    let start = Instant::now();
    let outputs = match task.as_str() {
        "table1" => table1::table(&ws, extended)?,
        "figure1" => table1::figure(&ws)?,
        "isotropic" => isotropic::isotropic(&ws)?,
        "robustness" => robustness::robustness(&ws, quick, check)?,
        "source-term" => source_term::source_term(&ws, quick, check)?,
        "teams" => teams::teams(&ws, quick, check)?,
        "multi-source" => multi_source::multi_source(&ws, quick, check)?,
        "reproduce" => {
            ensure!(
                !extended,
                "reproduce runs the main table; use `table1 --extended` for the other"
            );
            let mut files = table1::table(&ws, false)?;
            files.extend(table1::figure(&ws)?);
            files.extend(isotropic::isotropic(&ws)?);
            files
        }
        other => bail!("unknown task {other:?}; {USAGE}"),
    };
    let elapsed = start.elapsed().as_secs_f64();
    if check {
        let stale: Vec<String> = outputs
            .iter()
            .filter(|o| fs::read(ws.root.join(&o.path)).ok().as_deref() != Some(o.bytes.as_slice()))
            .map(|o| o.path.display().to_string())
            .collect();
        ensure!(
            stale.is_empty(),
            "generated files differ from the committed ones (run `cargo xtask {task}` and commit): {}",
            stale.join(", ")
        );
        eprintln!(
            "{} generated files are up to date ({elapsed:.0} s)",
            outputs.len()
        );
    } else {
        for o in &outputs {
            let path = ws.root.join(&o.path);
            if let Some(dir) = path.parent() {
                fs::create_dir_all(dir)?;
            }
            fs::write(&path, &o.bytes).with_context(|| format!("writing {}", path.display()))?;
            eprintln!("wrote {}", o.path.display());
        }
        eprintln!("done in {elapsed:.0} s");
    }
    Ok(())
}

#[cfg(unix)]
fn slurm_check(ws: &Workspace) -> Result<()> {
    slurm::check(ws)
}

#[cfg(not(unix))]
fn slurm_check(_: &Workspace) -> Result<()> {
    ensure!(
        std::env::var("CI").as_deref() != Ok("true"),
        "the slurm check must run in CI, and needs Linux"
    );
    eprintln!("slurm check SKIPPED: the test cluster runs on Linux only");
    Ok(())
}

/// `cargo xtask portable [--check] [--cpu NAME] [--seek PATH]`: it always checks (there is
/// nothing to write), so `--check` is accepted for symmetry with the other tasks.
fn portable_cli(flags: &[String]) -> Result<()> {
    let mut cpu = portable::DEFAULT_CPU.to_owned();
    let mut seek = None;
    let mut it = flags.iter();
    while let Some(flag) = it.next() {
        match flag.as_str() {
            "--check" => {}
            "--cpu" => cpu = it.next().context("--cpu needs a CPU name")?.clone(),
            "--seek" => {
                let path = it.next().context("--seek needs a path")?;
                seek = Some(fs::canonicalize(path).with_context(|| format!("--seek {path:?}"))?);
            }
            bad => bail!("unknown flag {bad:?}; {USAGE}"),
        }
    }
    let ws = Workspace::locate()?;
    let start = Instant::now();
    portable::portable(&ws, &cpu, seek.as_deref())?;
    eprintln!("done in {:.0} s", start.elapsed().as_secs_f64());
    Ok(())
}

/// The records of an `episodes.jsonl`, one JSON value per non-empty line.
pub(crate) fn read_jsonl(path: &Path) -> Result<Vec<serde_json::Value>> {
    let text = fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, line)| {
            serde_json::from_str(line).with_context(|| format!("{} line {}", path.display(), i + 1))
        })
        .collect()
}

/// Mean and 95% half-width `1.96 sd / sqrt(n)` of a sample (NaN half-width below two).
pub(crate) fn mean_ci(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    if xs.len() < 2 {
        return (m, f64::NAN);
    }
    let v = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
    (m, 1.96 * (v / n).sqrt())
}

/// A generated file: its path relative to the workspace root and its content.
pub(crate) struct Output {
    pub(crate) path: PathBuf,
    pub(crate) bytes: Vec<u8>,
}

/// One traced episode drawn as a figure: what `Workspace::trace_figure` runs.
pub(crate) struct TraceFigure<'a> {
    /// The table's configuration.
    pub(crate) config: &'a str,
    /// The scenario's label.
    pub(crate) scenario: &'a str,
    /// The policy's name.
    pub(crate) policy: &'a str,
    /// Extra arguments of `seek trace` (`--world-at T`).
    pub(crate) trace_args: &'a [&'a str],
    /// Extra arguments of `seek plot` (`--label`, `--world-at`).
    pub(crate) plot_args: &'a [&'a str],
    /// The figure's title.
    pub(crate) title: &'a str,
    /// The figure's name under `docs/results/` (without extension).
    pub(crate) name: &'a str,
}

/// The workspace: its root, and the release `seek` binary (built on first use).
pub(crate) struct Workspace {
    pub(crate) root: PathBuf,
    scratch: PathBuf,
    seek: std::cell::OnceCell<PathBuf>,
}

impl Workspace {
    fn locate() -> Result<Self> {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"))
            .parent()
            .context("xtask lives in the workspace root")?
            .to_path_buf();
        let target =
            std::env::var_os("CARGO_TARGET_DIR").map_or_else(|| root.join("target"), PathBuf::from);
        Ok(Self {
            scratch: target.join("xtask"),
            root,
            seek: std::cell::OnceCell::new(),
        })
    }

    /// The folder that holds every task's scratch folders, `target/xtask/`.
    pub(crate) fn scratch_dir(&self) -> &Path {
        &self.scratch
    }

    /// A fresh scratch folder for one task's intermediate files.
    pub(crate) fn scratch(&self, name: &str) -> Result<PathBuf> {
        let dir = self.scratch.join(name);
        if dir.exists() {
            fs::remove_dir_all(&dir).with_context(|| format!("clearing {}", dir.display()))?;
        }
        fs::create_dir_all(&dir)?;
        Ok(dir)
    }

    /// Traces episode 0 of `figure.policy` in `figure.scenario` into `scratch`, plots it and
    /// returns the SVG and the PNG as `docs/results/NAME.{svg,png}`.
    pub(crate) fn trace_figure(
        &self,
        scratch: &Path,
        figure: &TraceFigure<'_>,
    ) -> Result<Vec<Output>> {
        let trace = scratch.join(format!(
            "{}-{}-0.json",
            figure.scenario.replace('/', "-"),
            figure.policy
        ));
        let trace_str = trace.to_str().context("non-UTF-8 path")?;
        let mut args = vec![
            "trace",
            figure.config,
            "--scenario",
            figure.scenario,
            "--policy",
            figure.policy,
            "--episode",
            "0",
        ];
        args.extend_from_slice(figure.trace_args);
        args.extend(["--out", trace_str]);
        self.seek(&args)?;
        let out = scratch.join(figure.name);
        let out_str = out.to_str().context("non-UTF-8 path")?;
        let mut args = vec!["plot", trace_str];
        args.extend_from_slice(figure.plot_args);
        args.extend(["--title", figure.title, "--out", out_str]);
        self.seek(&args)?;
        ["svg", "png"]
            .into_iter()
            .map(|ext| {
                Ok(Output {
                    path: PathBuf::from(format!("docs/results/{}.{ext}", figure.name)),
                    bytes: fs::read(format!("{out_str}.{ext}"))?,
                })
            })
            .collect()
    }

    /// Runs the table configuration `config` (experiment `name`) and returns its records in
    /// episode order, so that neither threads nor resumption change a digit. `quick`: that
    /// many episodes per row into the folder given. Otherwise every episode into the folder
    /// `kept` of the scratch space, kept across invocations and resumed (`seek run
    /// --resume`), cleared first when `fresh` (a `--check` never trusts episodes an older
    /// build recorded).
    pub(crate) fn run_table(
        &self,
        config: &str,
        name: &str,
        kept: &str,
        quick: Option<(&Path, u64)>,
        fresh: bool,
    ) -> Result<Vec<serde_json::Value>> {
        let run_dir = match quick {
            Some((dir, _)) => dir.to_path_buf(),
            None => {
                let kept = self.scratch_dir().join(kept);
                if fresh && kept.exists() {
                    fs::remove_dir_all(&kept)
                        .with_context(|| format!("clearing {}", kept.display()))?;
                }
                fs::create_dir_all(&kept)?;
                kept
            }
        };
        let out = run_dir.to_str().context("non-UTF-8 path")?;
        let episodes = quick.map(|(_, n)| n.to_string());
        let mut args = vec!["run", config, "--out", out, "--quiet"];
        match &episodes {
            Some(n) => args.extend(["--episodes", n]),
            None => args.push("--resume"),
        }
        self.seek(&args)?;
        let mut records = read_jsonl(&run_dir.join(name).join("episodes.jsonl"))?;
        records.sort_by_key(|r| r["episode"].as_u64());
        Ok(records)
    }

    /// The release `seek` binary, built on first use.
    ///
    /// Built with `--workspace` so that the features of its dependencies are unified over
    /// the whole workspace, as they are in the Python package's build (maturin, release):
    /// that build then reuses every compiled dependency of the binary and compiles only
    /// PyO3, rust-numpy and the bindings (a `--package seek-runner` build leaves out the
    /// features PyO3's macros need of `syn`, so every derive macro and every crate above
    /// it would be compiled twice).
    pub(crate) fn seek_binary(&self) -> Result<&Path> {
        if self.seek.get().is_none() {
            let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
            eprintln!("building the release seek binary ...");
            let status = Command::new(cargo)
                .current_dir(&self.root)
                .args([
                    "build",
                    "--release",
                    "--quiet",
                    "--workspace",
                    "--bin",
                    "seek",
                ])
                .status()
                .context("running cargo build")?;
            ensure!(status.success(), "cargo build of the seek binary failed");
            let target = self.scratch.parent().context("target folder")?;
            let exe = target
                .join("release")
                .join(format!("seek{}", std::env::consts::EXE_SUFFIX));
            ensure!(exe.exists(), "no seek binary at {}", exe.display());
            let _ = self.seek.set(exe);
        }
        Ok(self.seek.get().expect("set above"))
    }

    /// Runs `seek ARGS` in the workspace root; fails with its stderr on a non-zero exit.
    pub(crate) fn seek(&self, args: &[&str]) -> Result<()> {
        let exe = self.seek_binary()?;
        eprintln!("seek {}", args.join(" "));
        let status = Command::new(exe)
            .current_dir(&self.root)
            .args(args)
            .status()
            .with_context(|| format!("running {}", exe.display()))?;
        ensure!(status.success(), "`seek {}` failed", args.join(" "));
        Ok(())
    }
}
