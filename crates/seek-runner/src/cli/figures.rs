//! The figure commands of the `seek` command line: `seek plot`, `seek animate` and
//! `seek view`, each drawing traces written by `seek trace`.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;

use super::at_least_one;
use crate::animate::{AnimateOptions, AnimationSeries};
use crate::plot::{PALETTE, PlotOptions, PlotSeries, parse_colour, plot_traces};
use crate::timeline::Timeline;
use crate::{Registry, TraceFile, load_trace};

#[derive(Debug, Args)]
pub(super) struct PlotArgs {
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
    /// Draw the world at time T under the trajectories (puffs as discs, a movie's frame as
    /// cells), from the first trace's snapshots (`seek trace --world-at T`).
    #[arg(long = "world-at", value_name = "T")]
    world_at: Option<f64>,
}

#[derive(Debug, Args)]
pub(super) struct AnimateArgs {
    /// Trace files written by `seek trace --frames K`, shown side by side on one clock.
    #[arg(required = true)]
    traces: Vec<PathBuf>,
    /// The GIF to write.
    #[arg(long, value_name = "FILE.gif")]
    out: PathBuf,
    /// Panel title of each trace, in order (default: the policy).
    #[arg(long, value_name = "LABEL")]
    label: Vec<String>,
    /// Colour of each trace, in order: a name or #rrggbb (default: red, green, ...).
    #[arg(long = "color", alias = "colour", value_name = "COLOR")]
    color: Vec<String>,
    /// At most N pictures: one per decision when there are fewer, else evenly spaced in time.
    #[arg(long, value_name = "N", default_value_t = 120, value_parser = at_least_one)]
    max_frames: usize,
    /// Milliseconds per picture.
    #[arg(long, value_name = "MS", default_value_t = 100)]
    frame_ms: u32,
    /// Also write the last picture (or the one at --png-time) as PNG.
    #[arg(long, value_name = "FILE.png")]
    png: Option<PathBuf>,
    /// The simulated time of the --png picture, seconds (default: the end).
    #[arg(long, value_name = "SECONDS")]
    png_time: Option<f64>,
}

#[derive(Debug, Args)]
pub(super) struct ViewArgs {
    /// A trace written by `seek trace --frames K`.
    trace: PathBuf,
    /// The HTML file to write.
    #[arg(long, value_name = "FILE.html")]
    out: PathBuf,
    /// The page's title (default: the experiment, scenario, policy and episode).
    #[arg(long)]
    title: Option<String>,
}

/// At most one `--label` and one `--color` per trace (`seek plot`, `seek animate`).
fn check_labels_and_colours(traces: usize, labels: &[String], colours: &[String]) -> Result<()> {
    if labels.len() > traces || colours.len() > traces {
        bail!(
            "{traces} traces but {} --label and {} --color: at most one of each per trace",
            labels.len(),
            colours.len()
        );
    }
    Ok(())
}

/// The colour of trace `i`: its `--color`, else the palette's.
fn colour_of(i: usize, colours: &[String]) -> Result<plotters::style::RGBColor> {
    match colours.get(i) {
        Some(c) => parse_colour(c).with_context(|| {
            format!("--color {c}: not a colour (a name such as red or green, or #rrggbb)")
        }),
        None => Ok(PALETTE[i % PALETTE.len()]),
    }
}

pub(super) fn plot(args: PlotArgs, registry: &Registry) -> Result<()> {
    check_labels_and_colours(args.traces.len(), &args.label, &args.color)?;
    let mut series = Vec::with_capacity(args.traces.len());
    for (i, path) in args.traces.iter().enumerate() {
        let text = std::fs::read_to_string(path).with_context(|| path.display().to_string())?;
        let trace: TraceFile = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a trace of seek trace", path.display()))?;
        let colour = colour_of(i, &args.color)?;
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
    let world = match args.world_at {
        Some(t) => {
            let first = &series[0].trace;
            let Some(snapshot) = first.world.iter().find(|w| w.time == t) else {
                let times: Vec<String> = first.world.iter().map(|w| w.time.to_string()).collect();
                bail!(
                    "--world-at {t}: {} holds the world at {}; trace it with seek trace --world-at {t}",
                    args.traces[0].display(),
                    if times.is_empty() {
                        "no time".to_owned()
                    } else {
                        times.join(", ")
                    }
                );
            };
            Some(snapshot.clone())
        }
        None => None,
    };
    let options = PlotOptions {
        title: args.title,
        height: args.height,
        log_scale: !args.linear,
        world,
    };
    let (svg, png) = plot_traces(&series, &options, &prefix, registry)?;
    println!("figure: {}", svg.display());
    println!("figure: {}", png.display());
    Ok(())
}

pub(super) fn animate(args: AnimateArgs) -> Result<()> {
    check_labels_and_colours(args.traces.len(), &args.label, &args.color)?;
    let mut series = Vec::with_capacity(args.traces.len());
    for (i, path) in args.traces.iter().enumerate() {
        let trace = load_trace(path)?;
        let colour = colour_of(i, &args.color)?;
        series.push(AnimationSeries {
            timeline: Timeline::from_trace(&trace, path)?,
            label: args.label.get(i).cloned().unwrap_or(trace.policy),
            colour,
        });
    }
    let options = AnimateOptions {
        max_frames: args.max_frames,
        frame_ms: args.frame_ms,
        ..AnimateOptions::default()
    };
    let clock = Instant::now();
    let animation = crate::animate::animate(&series, &options)?;
    crate::files::write_atomic(&args.out, &animation.bytes)?;
    println!(
        "animation: {} ({} pictures of {} x {}, {} kB, {:.1} s)",
        args.out.display(),
        animation.frames,
        animation.size.0,
        animation.size.1,
        animation.bytes.len().div_ceil(1000),
        clock.elapsed().as_secs_f64()
    );
    if let Some(png) = &args.png {
        let t = args.png_time.unwrap_or(f64::INFINITY);
        crate::animate::write_picture(&series, t, png)?;
        println!("picture: {}", png.display());
    }
    Ok(())
}

pub(super) fn view(args: ViewArgs) -> Result<()> {
    let trace = load_trace(&args.trace)?;
    let timeline = Timeline::from_trace(&trace, &args.trace)?;
    let title = args.title.unwrap_or_else(|| {
        format!(
            "{}: {}, {} episode {}",
            trace.experiment, trace.scenario, trace.policy, trace.episode
        )
    });
    let html = crate::view::render_view(&timeline, &title)?;
    crate::files::write_atomic(&args.out, html.as_bytes())?;
    println!(
        "viewer: {} ({} kB, {} positions)",
        args.out.display(),
        html.len().div_ceil(1000),
        timeline.decisions.len()
    );
    Ok(())
}
