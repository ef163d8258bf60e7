//! The `seek` command line as a library: run source-seeking experiments, merge shards,
//! trace and plot episodes, check configurations.
//!
//! [`main`] takes the [`Registry`] the configurations' names are looked up in, so a crate
//! that adds fields, sensors, reward terms or policies of its own gets the whole command
//! line in a `main` of one line (the `seek` binary is `cli::main(Registry::standard())`):
//!
//! ```no_run
//! use std::process::ExitCode;
//! use seek_runner::Registry;
//!
//! fn main() -> ExitCode {
//!     let registry = Registry::standard(); // .with_field(...), .with_policy(...), ...
//!     seek_runner::cli::main(registry)
//! }
//! ```
//!
//! Exit status 0 on success; on any error, 1 with one line on stderr saying why (2 for a
//! command line that does not parse). One clap subcommand per job, each run by one function
//! of this module or, for the figures (`plot`, `animate`, `view`), of its `figures` module.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::trace::find_trace_job;
use crate::{
    EpisodeRecord, Overrides, Progress, Registry, RunOptions, Shard, load_experiment, merge_runs,
    run_experiment, trace_episode_with_frames,
};
use figures::{AnimateArgs, PlotArgs, ViewArgs, animate, plot, view};

mod figures;

/// Bayesian source seeking experiments.
#[derive(Debug, Parser)]
#[command(
    name = "seek",
    version,
    about = "Bayesian source seeking experiments: run configurations, merge shards, trace and plot episodes"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run every episode of a configuration; write episodes.jsonl and summaries.
    Run(RunArgs),
    /// Join the shards of a run (or any parts of it) into one result.
    Merge(MergeArgs),
    /// Run one episode with a full trace (JSON), for plots and inspection.
    Trace(TraceArgs),
    /// Draw traces over the field, as SVG and PNG.
    Plot(PlotArgs),
    /// Validate a configuration and list its scenarios and policies (or, with --list, the
    /// registered field models, sensor models, policy kinds and reward terms).
    Check(CheckArgs),
    /// Animate traces side by side as a GIF: posterior, path, measurements, plan, entropy.
    Animate(AnimateArgs),
    /// Write one self-contained HTML viewer of a trace (time slider, play, hover).
    View(ViewArgs),
    /// Record a world's concentration movie (.npy, and optionally an animated GIF): what a
    /// replay world reads back.
    World(WorldArgs),
    /// Fit the robot's plume model (release rate, diffusivity, lifetime) to a world's mean
    /// hits per measurement, from a long recording; print the keys and draw the fit.
    Fit(FitArgs),
}

#[derive(Debug, Args)]
struct FitArgs {
    /// The configuration (TOML) whose [scenario.world] to fit the [scenario.field] plume to.
    config: PathBuf,
    /// The scenario's label (needed when the configuration has a sweep).
    #[arg(long, value_name = "LABEL")]
    scenario: Option<String>,
    /// The episode whose world stream to record.
    #[arg(long, value_name = "I", default_value_t = 0)]
    episode: u64,
    /// Measurement windows to average (frames of the sensor's dt).
    #[arg(long, value_name = "N", default_value_t = 2000)]
    frames: usize,
    /// Write PREFIX.json (the fit) and PREFIX.svg, PREFIX.png (the figure).
    #[arg(long, value_name = "PREFIX")]
    out: Option<PathBuf>,
    /// Master seed, instead of the configuration's.
    #[arg(long, value_name = "S")]
    seed: Option<u64>,
}

#[derive(Debug, Args)]
struct WorldArgs {
    /// The configuration (TOML) whose [scenario.world] to record.
    config: PathBuf,
    /// The scenario's label (needed when the configuration has a sweep).
    #[arg(long, value_name = "LABEL")]
    scenario: Option<String>,
    /// The episode whose world stream and source to record.
    #[arg(long, value_name = "I", default_value_t = 0)]
    episode: u64,
    /// Frames to record.
    #[arg(long, value_name = "N")]
    frames: usize,
    /// Seconds per frame.
    #[arg(long, value_name = "S", default_value_t = 1.0)]
    frame_time: f64,
    /// The movie: a float32 NumPy file of shape (frames, rows = y, columns = x).
    #[arg(long, value_name = "FILE.npy")]
    out: PathBuf,
    /// Also an animated GIF of the movie.
    #[arg(long, value_name = "FILE.gif")]
    gif: Option<PathBuf>,
    /// Pixels per cell in the GIF.
    #[arg(long, value_name = "P", default_value_t = 4, value_parser = at_least_one)]
    scale: usize,
    /// Master seed, instead of the configuration's.
    #[arg(long, value_name = "S")]
    seed: Option<u64>,
}

#[derive(Debug, Args)]
struct RunArgs {
    /// The configuration (TOML).
    config: PathBuf,
    /// Write results under DIR/NAME/.
    #[arg(long, value_name = "DIR", default_value = "results")]
    out: PathBuf,
    /// Episodes per (scenario, policy), instead of the configuration's.
    #[arg(long, value_name = "N")]
    episodes: Option<u64>,
    /// Master seed, instead of the configuration's.
    #[arg(long, value_name = "S")]
    seed: Option<u64>,
    /// Worker threads (default: one per core).
    #[arg(long, value_name = "N", value_parser = at_least_one)]
    threads: Option<usize>,
    /// Continue the run in the output folder, skipping the episodes it has.
    #[arg(long)]
    resume: bool,
    /// Run part K of N (1 <= K <= N) into DIR/NAME/shards/K-of-N/; join with `seek merge`.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
    /// No progress bar and no summary table: only where the results are.
    #[arg(long)]
    quiet: bool,
}

#[derive(Debug, Args)]
struct MergeArgs {
    /// Run folders (DIR/NAME/, whose shards/* are taken) or shard folders.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// Write under DIR/NAME/ (default: the first input if it is a run folder with
    /// shards, else results/NAME/).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Merge even if some episodes are missing.
    #[arg(long)]
    partial: bool,
    /// Only say where the result is.
    #[arg(long)]
    quiet: bool,
}

#[derive(Debug, Args)]
struct TraceArgs {
    /// The configuration (TOML).
    config: PathBuf,
    /// The policy's name ([policies.NAME]).
    #[arg(long)]
    policy: String,
    /// The episode's index.
    #[arg(long, value_name = "I")]
    episode: u64,
    /// The scenario's label (needed when the configuration has a sweep).
    #[arg(long, value_name = "LABEL")]
    scenario: Option<String>,
    /// A posterior snapshot every K measurements, full f64, after measurements 1, 1 + K,
    /// 1 + 2K, ... (default: none). A team's round is one measurement per robot, so K
    /// equal to the team's size snapshots after robot 0's of each round; K = 1 keeps the
    /// belief each round's plans were made on (the round's last).
    #[arg(long, value_name = "K", default_value_t = 0)]
    snapshots: usize,
    /// A compact posterior frame (16 bits per cell) every K measurements, for `seek
    /// animate` and `seek view` (0: none); counted as --snapshots counts.
    #[arg(long, value_name = "K", default_value_t = 1)]
    frames: usize,
    /// Master seed, instead of the configuration's.
    #[arg(long, value_name = "S")]
    seed: Option<u64>,
    /// The JSON file to write ("-": standard output); default
    /// results/NAME/traces/SCENARIO.POLICY.EPISODE.json.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// The world (its puffs, or its movie's frame) at time T, kept in the trace for
    /// `seek plot --world-at T`; repeatable.
    #[arg(long = "world-at", value_name = "T")]
    world_at: Vec<f64>,
}

#[derive(Debug, Args)]
struct CheckArgs {
    /// The configuration (TOML).
    #[arg(required_unless_present = "list")]
    config: Option<PathBuf>,
    /// List what a configuration may name: every registered model, kind and term.
    #[arg(long)]
    list: bool,
}

/// A count of at least one.
fn at_least_one(s: &str) -> std::result::Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(format!("must be a whole number >= 1, got {s}")),
    }
}

/// The progress bar on stderr: episodes done, rate, time left.
struct Bar {
    bar: ProgressBar,
}

impl Bar {
    fn new(quiet: bool) -> Self {
        let target = if quiet || !std::io::stderr().is_terminal() {
            ProgressDrawTarget::hidden()
        } else {
            ProgressDrawTarget::stderr()
        };
        let bar = ProgressBar::with_draw_target(Some(0), target);
        bar.set_style(
            ProgressStyle::with_template(
                "{bar:40.cyan/blue} {pos}/{len} episodes  {rate}  {elapsed_precise} elapsed, ETA {eta_precise}",
            )
            .expect("a valid template")
            .with_key(
                "rate",
                |state: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                    let r = state.per_sec();
                    let _ = if r >= 10.0 {
                        write!(w, "{r:.0} episodes/s")
                    } else {
                        write!(w, "{r:.2} episodes/s")
                    };
                },
            ),
        );
        Self { bar }
    }
}

impl Progress for Bar {
    fn start(&mut self, pending: usize, _done: usize) {
        self.bar.set_length(pending as u64);
        self.bar.enable_steady_tick(Duration::from_millis(500));
    }

    fn episode(&mut self, _record: &EpisodeRecord) {
        self.bar.inc(1);
    }
}

fn overrides(episodes: Option<u64>, seed: Option<u64>) -> Overrides {
    Overrides { episodes, seed }
}

fn run(args: RunArgs, registry: &Registry) -> Result<()> {
    let shard = args.shard.as_deref().map(str::parse::<Shard>).transpose()?;
    let experiment = load_experiment(&args.config, overrides(args.episodes, args.seed), registry)?;
    let options = RunOptions {
        out: args.out.clone(),
        threads: args.threads,
        resume: args.resume,
        shard,
    };
    let mut bar = Bar::new(args.quiet);
    let clock = Instant::now();
    let report = run_experiment(&experiment, &options, &mut bar);
    bar.bar.finish_and_clear();
    let report = report?;
    if let Some(holder) = &report.stale_lock {
        eprintln!(
            "seek: note: {} was left locked by a run that did not finish ({holder}); this run took it over",
            report.dir.display()
        );
    }
    let mut out = std::io::stdout().lock();
    if !args.quiet {
        writeln!(out, "{}", report.summary.to_markdown())?;
        writeln!(
            out,
            "ran {} episodes ({} already recorded) in {:.1} s",
            report.ran,
            report.skipped,
            clock.elapsed().as_secs_f64()
        )?;
    }
    writeln!(out, "results: {}", report.dir.display())?;
    Ok(())
}

fn merge(args: MergeArgs) -> Result<()> {
    let report = merge_runs(&args.inputs, args.out.as_deref(), args.partial)?;
    let mut out = std::io::stdout().lock();
    if !args.quiet {
        writeln!(out, "{}", report.summary.to_markdown())?;
        writeln!(
            out,
            "merged {} episodes from {} folders ({} missing)",
            report.episodes,
            report.inputs.len(),
            report.missing
        )?;
    }
    writeln!(out, "results: {}", report.dir.display())?;
    Ok(())
}

/// A label made safe for a file name.
fn file_safe(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

fn trace(args: TraceArgs, registry: &Registry) -> Result<()> {
    let experiment = load_experiment(&args.config, overrides(None, args.seed), registry)?;
    let job = find_trace_job(
        &experiment,
        args.scenario.as_deref(),
        &args.policy,
        args.episode,
    )?;
    let mut trace = trace_episode_with_frames(&experiment, job, args.snapshots, args.frames)?;
    if !args.world_at.is_empty() {
        trace.world =
            crate::trace::world_snapshots(&experiment, job, trace.source, &args.world_at)?;
    }
    let mut json = serde_json::to_string(&trace)?;
    json.push('\n');
    let path = args.out.unwrap_or_else(|| {
        Path::new("results")
            .join(&experiment.name)
            .join("traces")
            .join(format!(
                "{}.{}.{}.json",
                file_safe(&trace.scenario),
                file_safe(&trace.policy),
                trace.episode
            ))
    });
    if path.as_os_str() == "-" {
        std::io::stdout().lock().write_all(json.as_bytes())?;
        return Ok(());
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| dir.display().to_string())?;
    }
    crate::files::write_atomic(&path, json.as_bytes())?;
    println!(
        "{} episode {} in {}: found {}, {} steps, {} measurements, search time {} s",
        trace.policy,
        trace.episode,
        trace.scenario,
        trace.result.found,
        trace.result.trajectory_length,
        trace.result.measurements,
        trace.result.search_time
    );
    println!("trace: {}", path.display());
    Ok(())
}

fn world(args: WorldArgs, registry: &Registry) -> Result<()> {
    let experiment = load_experiment(&args.config, overrides(None, args.seed), registry)?;
    let recording = crate::movie::record(
        &experiment,
        args.scenario.as_deref(),
        args.episode,
        args.frames,
        args.frame_time,
    )?;
    // Both files or neither: the GIF is encoded before anything is written.
    let gif = match &args.gif {
        Some(_) => Some(crate::movie::encode_gif(&recording, args.scale, 10)?),
        None => None,
    };
    for path in std::iter::once(&args.out).chain(args.gif.as_ref()) {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).with_context(|| dir.display().to_string())?;
        }
    }
    crate::movie::write_npy(&recording, &args.out)?;
    println!(
        "movie: {} ({} frames of {} s, {} x {} cells)",
        args.out.display(),
        recording.frames.len(),
        recording.frame_time,
        recording.grid.width(),
        recording.grid.height()
    );
    if let (Some(path), Some(bytes)) = (&args.gif, gif) {
        crate::files::write_atomic(path, &bytes)?;
        println!("gif: {}", path.display());
    }
    Ok(())
}

fn fit(args: FitArgs, registry: &Registry) -> Result<()> {
    let experiment = load_experiment(&args.config, overrides(None, args.seed), registry)?;
    let variant = crate::movie::variant(&experiment, args.scenario.as_deref())?;
    if variant.params.field.model != "plume" {
        bail!(
            "scenario {}: [scenario.field] model = \"{}\": only the plume is fitted",
            variant.label,
            variant.params.field.model
        );
    }
    let model: seek_field::PlumeParams = crate::registry::from_table(&variant.params.field.params)
        .map_err(|e| anyhow::anyhow!("scenario.field: {e}"))?;
    let dt = variant.scenario.costs().measurement_time;
    let recording = crate::movie::record(
        &experiment,
        Some(&variant.label),
        args.episode,
        args.frames,
        dt,
    )?;
    let source = crate::movie::source_of(&experiment, variant, args.episode)?;
    let fit = crate::fit::fit_plume(&recording, source, &model)?;
    println!(
        "# fitted to {} windows of {dt} s of scenario {}: deviance {:.1} (as configured: {:.1})",
        fit.frames, variant.label, fit.deviance, fit.deviance_as_configured
    );
    println!(
        "release_rate = {}\ndiffusivity = {}\nlifetime = {}",
        fit.release_rate, fit.diffusivity, fit.lifetime
    );
    if let Some(prefix) = &args.out {
        let (svg, png) = crate::fit::plot_fit(&fit, prefix)?;
        let mut json = serde_json::to_string_pretty(&fit)?;
        json.push('\n');
        let mut path = prefix.as_os_str().to_owned();
        path.push(".json");
        crate::files::write_atomic(Path::new(&path), json.as_bytes())?;
        println!(
            "# fit: {}\n# figure: {}, {}",
            Path::new(&path).display(),
            svg.display(),
            png.display()
        );
    }
    Ok(())
}

fn check(args: CheckArgs, registry: &Registry) -> Result<()> {
    let mut out = std::io::stdout().lock();
    if args.list {
        write!(out, "{}", registry.describe())?;
    }
    let Some(config) = args.config else {
        return Ok(());
    };
    let experiment = load_experiment(&config, Overrides::default(), registry)?;
    writeln!(
        out,
        "{}: seed {}, {} episodes in all",
        experiment.name,
        experiment.seed,
        experiment.jobs().len()
    )?;
    for v in &experiment.variants {
        let names: Vec<String> = v
            .policies
            .iter()
            .map(|p| format!("{} ({})", p.name, p.kind))
            .collect();
        writeln!(
            out,
            "  scenario \"{}\": {} episodes of {}",
            v.label,
            v.episodes,
            names.join(", ")
        )?;
    }
    Ok(())
}

/// The `seek` command line with the names of `registry`: parses the process's arguments,
/// runs the subcommand, prints one line on stderr for an error, and returns the exit
/// status (0, 1 for an error, 2 for a command line that does not parse).
#[must_use]
pub fn main(registry: Registry) -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e)
            if matches!(
                e.kind(),
                clap::error::ErrorKind::DisplayHelp
                    | clap::error::ErrorKind::DisplayVersion
                    | clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            ) =>
        {
            e.exit()
        }
        Err(e) => {
            // One line, like every other error: clap's first line, without its usage block.
            let text = e.render().to_string();
            let first = text.lines().next().unwrap_or_default();
            let first = first.strip_prefix("error: ").unwrap_or(first);
            eprintln!("seek: error: {first} (see seek --help)");
            return ExitCode::from(2);
        }
    };
    let result = match cli.command {
        Command::Run(a) => run(a, &registry),
        Command::Merge(a) => merge(a),
        Command::Trace(a) => trace(a, &registry),
        Command::Plot(a) => plot(a, &registry),
        Command::Check(a) => check(a, &registry),
        Command::Animate(a) => animate(a),
        Command::View(a) => view(a),
        Command::World(a) => world(a, &registry),
        Command::Fit(a) => fit(a, &registry),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let message = format!("{e:#}").replace('\n', " ");
            eprintln!("seek: error: {message}");
            ExitCode::FAILURE
        }
    }
}
