//! Where a team's search time goes, from traces (`docs/teams.md`, "Where a team's time
//! goes"): each trace's search is split at the first moment one of its robots is within
//! `--radius` cells (Manhattan) of the source.
//!
//! ```text
//! seek trace CONFIG --policy P --scenario S --episode N --frames 0 --snapshots 1 --out DIR/N.json
//! cargo run --release -p seek-runner --example team_phases -- --radius 10 DIR/*.json
//! ```
//!
//! With a posterior snapshot after every measurement (`--snapshots 1`: the last one before a
//! round's plans is the belief they were planned on), it also says how much of the belief
//! the plans of the rounds after that moment walk over, and its entropy then.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use seek_core::Cell;
use seek_runner::load_trace;
use seek_runner::summary::Stat;
use seek_sim::TraceEvent;

/// One trace's split.
struct Phases {
    time: f64,
    shortest: usize,
    steps: usize,
    rounds: usize,
    near_at: f64,
    rounds_after: usize,
    /// The belief each plan after the split walks over, and that of each round's plans together.
    plan_mass: Vec<f64>,
    round_mass: Vec<f64>,
    /// The belief's entropy (bits) after each of those rounds' measurements.
    round_entropy: Vec<f64>,
}

fn mass(probs: &[f64], width: usize, cells: &BTreeSet<Cell>) -> f64 {
    cells.iter().map(|c| probs[c.y * width + c.x]).sum()
}

fn phases(path: &Path, radius: usize) -> Result<Phases, String> {
    let trace = load_trace(path).map_err(|e| e.to_string())?;
    let width = trace.grid[0];
    let source = trace.source;
    let starts: Vec<Cell> = if trace.robot_paths.is_empty() {
        vec![trace.start]
    } else {
        trace
            .robot_paths
            .iter()
            .filter_map(|p| p.first().copied())
            .collect()
    };
    let shortest = starts
        .iter()
        .map(|s| s.manhattan(source))
        .min()
        .unwrap_or(0);
    let mut near_at = starts
        .iter()
        .any(|s| s.manhattan(source) <= radius)
        .then_some(0.0);
    let (mut step_times, mut measure_times) = (BTreeSet::new(), BTreeSet::new());
    let mut rounds_before = 0;
    let mut posterior: Option<&[f64]> = None;
    let (mut plan_mass, mut round_mass, mut round_entropy) = (Vec::new(), Vec::new(), Vec::new());
    let mut round_cells = BTreeSet::new();
    let (mut entropy, mut posterior_entropy) = (f64::NAN, f64::NAN);
    for event in &trace.events {
        match event {
            TraceEvent::Measurement {
                time, entropy_bits, ..
            } => {
                measure_times.insert(time.to_bits());
                entropy = *entropy_bits;
            }
            TraceEvent::Step { time, cell, .. } => {
                step_times.insert(time.to_bits());
                if near_at.is_none() && cell.manhattan(source) <= radius {
                    near_at = Some(*time);
                    rounds_before = measure_times.len();
                }
            }
            TraceEvent::Posterior { probs, .. } => {
                if let Some(p) = posterior.filter(|_| !round_cells.is_empty()) {
                    round_mass.push(mass(p, width, &round_cells));
                    round_entropy.push(posterior_entropy);
                }
                round_cells.clear();
                posterior = Some(probs);
                posterior_entropy = entropy;
            }
            TraceEvent::Plan { steps, .. } => {
                if let (Some(p), Some(_)) = (posterior, near_at) {
                    let cells: BTreeSet<Cell> = steps.iter().copied().collect();
                    plan_mass.push(mass(p, width, &cells));
                    round_cells.extend(cells);
                }
            }
            _ => {}
        }
    }
    if let Some(p) = posterior.filter(|_| !round_cells.is_empty()) {
        round_mass.push(mass(p, width, &round_cells));
        round_entropy.push(posterior_entropy);
    }
    let time = trace.result.search_time;
    Ok(Phases {
        time,
        shortest,
        steps: step_times.len(),
        rounds: measure_times.len(),
        near_at: near_at.unwrap_or(time),
        rounds_after: measure_times.len() - rounds_before,
        plan_mass,
        round_mass,
        round_entropy,
    })
}

fn mean(values: impl Iterator<Item = f64>) -> f64 {
    Stat::of(&values.collect::<Vec<_>>()).map_or(f64::NAN, |s| s.mean)
}

fn main() -> ExitCode {
    let mut radius = 10;
    let mut files = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        if arg == "--radius" {
            let value = args.next().unwrap_or_default();
            match value.parse::<usize>() {
                Ok(r) => radius = r,
                Err(_) => {
                    eprintln!("--radius: must be a count of cells, got \"{value}\"");
                    return ExitCode::FAILURE;
                }
            }
        } else {
            files.push(PathBuf::from(arg));
        }
    }
    if files.is_empty() {
        eprintln!("usage: team_phases [--radius R] TRACE.json...");
        return ExitCode::FAILURE;
    }
    let mut all = Vec::with_capacity(files.len());
    for f in &files {
        match phases(f, radius) {
            Ok(p) => all.push(p),
            Err(e) => {
                // The trace's error names the file.
                eprintln!("{e}");
                return ExitCode::FAILURE;
            }
        }
    }
    // Mean and 95% half-width as the run summaries give them (Student's t).
    let time = Stat::of(&all.iter().map(|p| p.time).collect::<Vec<_>>());
    let (time, half) = time.map_or((f64::NAN, f64::NAN), |s| {
        (s.mean, s.ci95.unwrap_or(f64::NAN))
    });
    let plans: Vec<f64> = all
        .iter()
        .flat_map(|p| p.plan_mass.iter().copied())
        .collect();
    let under = plans.iter().filter(|&&m| m < 0.01).count();
    println!(
        "| traces | time (s) | shortest walk | walked beyond it | rounds | first robot within {radius} cells (s) | from there to the source (s) | rounds of it | plans after it holding < 1% of the belief | belief the round's plans walk over | its entropy (bits) |"
    );
    println!("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    println!(
        "| {} | {:.1} ± {:.1} | {:.1} | {:.1} | {:.2} | {:.1} | {:.1} | {:.2} | {} of {} | {:.2} | {:.2} |",
        all.len(),
        time,
        half,
        mean(all.iter().map(|p| p.shortest as f64)),
        mean(all.iter().map(|p| p.steps as f64 - p.shortest as f64)),
        mean(all.iter().map(|p| p.rounds as f64)),
        mean(all.iter().map(|p| p.near_at)),
        mean(all.iter().map(|p| p.time - p.near_at)),
        mean(all.iter().map(|p| p.rounds_after as f64)),
        under,
        plans.len(),
        mean(all.iter().flat_map(|p| p.round_mass.iter().copied())),
        mean(all.iter().flat_map(|p| p.round_entropy.iter().copied())),
    );
    ExitCode::SUCCESS
}
