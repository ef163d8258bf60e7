//! `seek`: run source-seeking experiments, merge shards, trace and plot episodes.
//!
//! Exit status 0 on success; on any error, 1 with one line on stderr saying why (2 for a
//! command line that does not parse).

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use seek_runner::plot::{PALETTE, PlotOptions, PlotSeries, parse_colour, plot_traces};
use seek_runner::trace::find_trace_job;
use seek_runner::{
    EpisodeRecord, Overrides, Progress, Registry, RunOptions, Shard, TraceFile, load_experiment,
    merge_runs, run_experiment, trace_episode,
};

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
    /// Validate a configuration and list its scenarios and policies.
    Check(CheckArgs),
}

#[derive(Debug, Args)]
struct RunArgs {
    /// The configuration (TOML).
    config: PathBuf,
    /// Write results under DIR/<name>/.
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
    /// Run part K of N (1 <= K <= N) into DIR/<name>/shards/K-of-N/; join with `seek merge`.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
    /// No progress bar and no summary table: only where the results are.
    #[arg(long)]
    quiet: bool,
}

#[derive(Debug, Args)]
struct MergeArgs {
    /// Run folders (DIR/<name>/, whose shards/* are taken) or shard folders.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// Write under DIR/<name>/ (default: the first input if it is a run folder with
    /// shards, else results/<name>/).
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
    /// A posterior snapshot every K measurements (default: none).
    #[arg(long, value_name = "K", default_value_t = 0)]
    snapshots: usize,
    /// Master seed, instead of the configuration's.
    #[arg(long, value_name = "S")]
    seed: Option<u64>,
    /// The JSON file to write ("-": standard output); default
    /// results/<name>/traces/<scenario>.<policy>.<episode>.json.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
}

#[derive(Debug, Args)]
struct PlotArgs {
    /// Trace files written by `seek trace`, drawn in order over the first one's field.
    #[arg(required = true)]
    traces: Vec<PathBuf>,
    /// Write PREFIX.svg and PREFIX.png (default: the first trace's path without .json).
    #[arg(long, value_name = "PREFIX")]
    out: Option<PathBuf>,
    /// Legend label of each trace, in order (default: the policy and its counts).
    #[arg(long, value_name = "LABEL")]
    label: Vec<String>,
    /// Colour of each trace, in order: a name (red, green, blue, orange, ...) or #rrggbb
    /// (default: red, green, orange, ...).
    #[arg(long = "color", alias = "colour", value_name = "COLOR")]
    color: Vec<String>,
    /// Title (default: the experiment and the scenario).
    #[arg(long)]
    title: Option<String>,
    /// Image height in pixels.
    #[arg(long, default_value_t = 800)]
    height: u32,
    /// Colour the field by R instead of log10 R.
    #[arg(long)]
    linear: bool,
}

#[derive(Debug, Args)]
struct CheckArgs {
    /// The configuration (TOML).
    config: PathBuf,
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

fn run(args: RunArgs) -> Result<()> {
    let registry = Registry::standard();
    let shard = args.shard.as_deref().map(str::parse::<Shard>).transpose()?;
    let experiment = load_experiment(&args.config, overrides(args.episodes, args.seed), &registry)?;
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

fn trace(args: TraceArgs) -> Result<()> {
    let registry = Registry::standard();
    let experiment = load_experiment(&args.config, overrides(None, args.seed), &registry)?;
    let job = find_trace_job(
        &experiment,
        args.scenario.as_deref(),
        &args.policy,
        args.episode,
    )?;
    let trace = trace_episode(&experiment, job, args.snapshots)?;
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
    seek_runner::files::write_atomic(&path, json.as_bytes())?;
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

fn plot(args: PlotArgs) -> Result<()> {
    if args.label.len() > args.traces.len() || args.color.len() > args.traces.len() {
        bail!(
            "{} traces but {} --label and {} --color: at most one of each per trace",
            args.traces.len(),
            args.label.len(),
            args.color.len()
        );
    }
    let mut series = Vec::with_capacity(args.traces.len());
    for (i, path) in args.traces.iter().enumerate() {
        let text = std::fs::read_to_string(path).with_context(|| path.display().to_string())?;
        let trace: TraceFile = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a trace of seek trace", path.display()))?;
        let colour = match args.color.get(i) {
            Some(c) => parse_colour(c).with_context(|| {
                format!("--color {c}: not a colour (a name such as red or green, or #rrggbb)")
            })?,
            None => PALETTE[i % PALETTE.len()],
        };
        let label = args.label.get(i).cloned().unwrap_or_else(|| {
            format!(
                "{} ({} steps, {} measurements)",
                trace.policy, trace.result.trajectory_length, trace.result.measurements
            )
        });
        series.push(PlotSeries {
            trace,
            label,
            colour,
        });
    }
    let prefix = args
        .out
        .unwrap_or_else(|| args.traces[0].with_extension(""));
    let options = PlotOptions {
        title: args.title,
        height: args.height,
        log_scale: !args.linear,
    };
    let (svg, png) = plot_traces(&series, &options, &prefix)?;
    println!("figure: {}", svg.display());
    println!("figure: {}", png.display());
    Ok(())
}

fn check(args: CheckArgs) -> Result<()> {
    let experiment = load_experiment(&args.config, Overrides::default(), &Registry::standard())?;
    let mut out = std::io::stdout().lock();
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

fn main() -> ExitCode {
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
        Command::Run(a) => run(a),
        Command::Merge(a) => merge(a),
        Command::Trace(a) => trace(a),
        Command::Plot(a) => plot(a),
        Command::Check(a) => check(a),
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
