//! The robustness table (SPEC section 17): how each policy fares when its model is wrong,
//! from `configs/robustness.toml`.
//!
//! 1. Record the puff world's movie (`seek world`, frames of 1 s) into
//!    `target/movies/robustness-puff.npy`, the file the replay row reads. The configuration
//!    cannot load before the movie exists, so the recording reads a copy without the replay
//!    row.
//! 2. Fit the robot's plume to the puff and replay worlds (`seek fit`) and check that the
//!    configuration's plume keys for those rows are the fitted ones.
//! 3. Run the configuration (`--quick`: 2 episodes per cell, the CI's check) and render
//!    `docs/results/robustness{,-quick}.{md,csv}` and the fit's figure.
//!
//! The full table (4,800 episodes, about an hour and a half on two cores) keeps its episodes
//! in `target/xtask/robustness-run/` and runs with `seek run --resume`: an interrupted
//! `cargo xtask robustness` continues from the episodes already recorded, which the runner
//! guarantees gives the numbers of a run straight through. `--check` starts that folder
//! afresh, so that a check never trusts episodes an older build recorded.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::fs;
use std::path::PathBuf;

use anyhow::{Context, Result, ensure};
use serde_json::Value;

use crate::{Output, TraceFigure, Workspace, mean_ci};

const CONFIG: &str = "configs/robustness.toml";
const MOVIE: &str = "target/movies/robustness-puff.npy";
const POLICIES: [&str; 4] = [
    "blmpc",
    "expected-rate",
    "infotaxis",
    "space-aware-infotaxis",
];

/// Episodes per cell of the quick table (CI's check).
pub(crate) const QUICK_EPISODES: u64 = 2;

#[derive(Default)]
struct Cell {
    times: Vec<f64>,
    found: usize,
    unproven: u64,
}

/// The value of `key = ...` in the sweep row labelled `label` of the configuration's text.
fn row_value(config: &str, label: &str, key: &str) -> Result<f64> {
    let row = config
        .lines()
        .find(|l| l.contains(&format!("label = \"{label}\"")))
        .with_context(|| format!("{CONFIG} has no row labelled {label:?}"))?;
    let at = row
        .find(&format!("{key} = "))
        .with_context(|| format!("{CONFIG}: row {label:?} has no {key}"))?;
    let rest = &row[at + key.len() + 3..];
    let end = rest.find([',', ' ', '}']).unwrap_or(rest.len());
    rest[..end]
        .parse()
        .with_context(|| format!("{CONFIG}: row {label:?}: {key} is not a number"))
}

/// Runs the task; `quick` runs `QUICK_EPISODES` per cell into the `-quick` files; `fresh`
/// (the `--check`) clears the full table's kept episodes first.
pub(crate) fn robustness(ws: &Workspace, quick: bool, fresh: bool) -> Result<Vec<Output>> {
    let scratch = ws.scratch(if quick {
        "robustness-quick"
    } else {
        "robustness"
    })?;
    let config_text = fs::read_to_string(ws.root.join(CONFIG))?;

    // 1. The movie the replay row reads.
    let without_replay: String = config_text
        .lines()
        .filter(|l| !l.contains("kind = \"replay\""))
        .map(|l| format!("{l}\n"))
        .collect();
    let recording_config = scratch.join("robustness-record.toml");
    fs::write(&recording_config, without_replay)?;
    let recording_config = recording_config.to_str().context("non-UTF-8 path")?;
    fs::create_dir_all(ws.root.join("target/movies"))?;
    ws.seek(&[
        "world",
        recording_config,
        "--scenario",
        "puff",
        "--frames",
        "2000",
        "--frame-time",
        "1",
        "--out",
        MOVIE,
    ])?;

    // 2. The fits, and the configuration's plume keys against them.
    let mut outputs = Vec::new();
    for (label, figure) in [("puff", true), ("replay", false)] {
        let prefix = scratch.join(format!("fit-{label}"));
        let prefix_str = prefix.to_str().context("non-UTF-8 path")?;
        ws.seek(&[
            "fit",
            CONFIG,
            "--scenario",
            label,
            "--frames",
            "2000",
            "--out",
            prefix_str,
        ])?;
        let fit: Value = serde_json::from_slice(&fs::read(format!("{prefix_str}.json"))?)?;
        for key in ["release_rate", "diffusivity", "lifetime"] {
            let fitted = fit[key].as_f64().context("fit without a key")?;
            let configured = row_value(&config_text, label, key)?;
            ensure!(
                (configured - fitted).abs() <= 1e-3 * fitted.abs(),
                "{CONFIG}: row {label:?} has {key} = {configured}, but `seek fit` gives {fitted}: \
                 write the fitted value into the row"
            );
        }
        if figure {
            for ext in ["svg", "png", "json"] {
                outputs.push(Output {
                    path: PathBuf::from(format!("docs/results/robustness-puff-fit.{ext}")),
                    bytes: fs::read(format!("{prefix_str}.{ext}"))?,
                });
            }
        }
    }

    // A search over the puffs: BLMPC's first episode in the puff world, the puffs at 400 s.
    outputs.extend(ws.trace_figure(
        &scratch,
        &TraceFigure {
            config: CONFIG,
            scenario: "puff",
            policy: "blmpc",
            trace_args: &["--world-at", "400"],
            plot_args: &["--world-at", "400", "--label", "BLMPC, episode 0"],
            title: "BLMPC in the puff world, the puffs at t = 400 s",
            name: "robustness-puff-search",
        },
    )?);

    // 3. The table: the quick one in the scratch folder, the full one in a folder kept
    // across invocations and resumed.
    let quick_run = quick.then_some((scratch.as_path(), QUICK_EPISODES));
    let records = ws.run_table(CONFIG, "robustness", "robustness-run", quick_run, fresh)?;
    let mut cells: BTreeMap<(String, String), Cell> = BTreeMap::new();
    // The rows in the configuration's sweep order.
    let worlds: Vec<String> = config_text
        .lines()
        .filter_map(|l| l.split("label = \"").nth(1)?.split('"').next())
        .map(str::to_owned)
        .collect();
    for r in &records {
        let world = r["scenario"].as_str().context("record without scenario")?;
        let policy = r["policy"].as_str().context("record without policy")?;
        ensure!(
            worlds.iter().any(|w| w == world),
            "{CONFIG} has no row {world:?}, which the run recorded"
        );
        let cell = cells.entry((world.into(), policy.into())).or_default();
        cell.times
            .push(r["search_time"].as_f64().context("no search_time")?);
        cell.found += usize::from(r["found"].as_bool().context("no found")?);
        cell.unproven += r["unproven_plans"].as_u64().unwrap_or(0);
    }
    let n = cells.values().map(|c| c.times.len()).max().unwrap_or(0);
    let suffix = if quick { "-quick" } else { "" };
    let mut md = String::new();
    let mut csv = String::new();
    writeln!(
        md,
        "Generated by `cargo xtask robustness{}`, do not edit.\n",
        if quick { " --quick" } else { "" }
    )?;
    writeln!(md, "# Robustness: each policy when its model is wrong\n")?;
    writeln!(
        md,
        "`{CONFIG}`: the Table I geometry with wind (source (50, 10), start (85, 95), wind \
         (0, 1) cells/s), `max_time` 5,000 s, {n} episodes per cell, seed 2021. The robot's \
         model is the paper's plume in every row but the puff and replay rows, where it is \
         fitted to the world (`docs/results/robustness-puff-fit.png`); the world that draws \
         the measurements is the row's. Found: episodes that found the source within \
         `max_time`. Time: mean search time over every episode (failures count the time they \
         ran), ± the 95% half-width `1.96 sd / sqrt(n)`. Relative: the policy's mean time over \
         its own mean time in the `model` row. What each world is: `docs/worlds.md`.\n"
    )?;
    write!(md, "| world |")?;
    for p in POLICIES {
        write!(md, " {p}: found | time (s) | relative |")?;
    }
    writeln!(md)?;
    writeln!(md, "|---|{}", "---:|---:|---:|".repeat(POLICIES.len()))?;
    writeln!(csv, "# Generated by cargo xtask robustness, do not edit")?;
    writeln!(
        csv,
        "world,policy,episodes,found_rate,time_mean,time_ci95,relative,relative_ci95,unproven_plans"
    )?;
    let mut unproven_total = 0;
    for world in &worlds {
        write!(md, "| {world} |")?;
        for p in POLICIES {
            let key = (world.clone(), p.to_owned());
            let cell = cells
                .get(&key)
                .with_context(|| format!("no episodes of {p} in {world}"))?;
            let base = &cells[&("model".to_owned(), p.to_owned())];
            let (m, ci) = mean_ci(&cell.times);
            let (m0, ci0) = mean_ci(&base.times);
            let rel = m / m0;
            let rel_ci = rel * ((ci / m).powi(2) + (ci0 / m0).powi(2)).sqrt();
            let found = 100.0 * cell.found as f64 / cell.times.len() as f64;
            write!(
                md,
                " {found:.0}% | {m:.0} ± {ci:.0} | {rel:.2} ± {rel_ci:.2} |"
            )?;
            writeln!(
                csv,
                "{world},{p},{},{},{m},{ci},{rel},{rel_ci},{}",
                cell.times.len(),
                cell.found as f64 / cell.times.len() as f64,
                cell.unproven
            )?;
            if p == "blmpc" {
                unproven_total += cell.unproven;
            }
        }
        writeln!(md)?;
    }
    writeln!(
        md,
        "\nBLMPC's plans cut short by its solver's safety net (200,000 nodes here): \
         {unproven_total} in all (per row in the CSV's `unproven_plans`)."
    )?;
    outputs.push(Output {
        path: PathBuf::from(format!("docs/results/robustness{suffix}.md")),
        bytes: md.into_bytes(),
    });
    outputs.push(Output {
        path: PathBuf::from(format!("docs/results/robustness{suffix}.csv")),
        bytes: csv.into_bytes(),
    });
    Ok(outputs)
}
