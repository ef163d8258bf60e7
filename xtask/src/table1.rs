//! Table I and Fig. 1 of the paper, from `configs/table1.toml` (and the extended table from
//! `configs/table1-extended.toml`).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail, ensure};
use serde_json::Value;

use crate::{Output, Workspace, read_jsonl};

/// The scenarios of SPEC section 8, by label, with the paper's Table I values
/// (trajectory length, measurements, total search time) for process-aware (BLMPC) and
/// expected rate.
const SCENARIOS: [(&str, &str, [f64; 3], [f64; 3]); 2] = [
    (
        "without-wind",
        "Without wind",
        [254.7, 76.4, 636.7],
        [261.5, 261.5, 1569.0],
    ),
    (
        "with-wind",
        "With wind",
        [275.7, 65.1, 601.2],
        [252.7, 252.7, 1516.2],
    ),
];

const BLMPC: &str = "blmpc";
const EXPECTED_RATE: &str = "expected-rate";

/// Mean and 95% half-width of a column.
#[derive(Debug, Clone, Copy)]
struct Stat {
    mean: f64,
    ci95: f64,
}

#[derive(Debug)]
struct Row {
    scenario: String,
    policy: String,
    episodes: u64,
    found_rate: f64,
    trajectory_length: Stat,
    measurements: Stat,
    search_time: Stat,
}

fn number(row: &Value, key: &str) -> Result<f64> {
    row.get(key)
        .and_then(Value::as_f64)
        .with_context(|| format!("summary row without a number {key:?}: {row}"))
}

fn stat(row: &Value, name: &str) -> Result<Stat> {
    Ok(Stat {
        mean: number(row, &format!("{name}_mean"))?,
        ci95: number(row, &format!("{name}_ci95"))?,
    })
}

fn read_summary(path: &std::path::Path) -> Result<Vec<Row>> {
    let text = fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let doc: Value =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    let rows = doc
        .get("rows")
        .and_then(Value::as_array)
        .context("summary.json has no rows")?;
    rows.iter()
        .map(|r| {
            Ok(Row {
                scenario: r
                    .get("scenario")
                    .and_then(Value::as_str)
                    .context("row without scenario")?
                    .to_owned(),
                policy: r
                    .get("policy")
                    .and_then(Value::as_str)
                    .context("row without policy")?
                    .to_owned(),
                episodes: r
                    .get("episodes")
                    .and_then(Value::as_u64)
                    .context("row without episodes")?,
                found_rate: number(r, "found_rate")?,
                trajectory_length: stat(r, "trajectory_length")?,
                measurements: stat(r, "measurements")?,
                search_time: stat(r, "search_time")?,
            })
        })
        .collect()
}

/// Every episode of one (scenario, policy).
#[derive(Debug, Default)]
struct Episodes {
    measurements: Vec<f64>,
    search_time: Vec<f64>,
    found: Vec<bool>,
    /// Plans not proven optimal (the solver's node limit), summed over the episodes.
    unproven_plans: u64,
}

impl Episodes {
    /// Measurements and search times of the episodes that found the source.
    fn found_only(&self) -> (Vec<f64>, Vec<f64>) {
        let pick = |xs: &[f64]| {
            xs.iter()
                .zip(&self.found)
                .filter(|(_, f)| **f)
                .map(|(x, _)| *x)
                .collect()
        };
        (pick(&self.measurements), pick(&self.search_time))
    }
}

/// Per (scenario, policy): its episodes.
type Samples = BTreeMap<(String, String), Episodes>;

fn read_episodes(path: &std::path::Path) -> Result<Samples> {
    let mut out = Samples::new();
    for e in read_jsonl(path)? {
        let key = (
            e["scenario"]
                .as_str()
                .context("episode without scenario")?
                .to_owned(),
            e["policy"]
                .as_str()
                .context("episode without policy")?
                .to_owned(),
        );
        let entry = out.entry(key).or_default();
        entry.measurements.push(number(&e, "measurements")?);
        entry.search_time.push(number(&e, "search_time")?);
        entry
            .found
            .push(e["found"].as_bool().context("episode without found")?);
        entry.unproven_plans += e["unproven_plans"].as_u64().unwrap_or(0);
    }
    Ok(out)
}

/// The ratio of two independent sample means with a delta-method 95% half-width.
fn ratio(num: &[f64], den: &[f64]) -> (f64, f64) {
    let mean_var = |xs: &[f64]| {
        let n = xs.len() as f64;
        let m = xs.iter().sum::<f64>() / n;
        let v = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
        (m, v / n)
    };
    let ((a, va), (b, vb)) = (mean_var(num), mean_var(den));
    let r = a / b;
    (r, 1.96 * r * (va / (a * a) + vb / (b * b)).sqrt())
}

fn fmt_stat(s: Stat, digits: usize) -> String {
    format!("{:.digits$} ± {:.digits$}", s.mean, s.ci95)
}

fn scenario_title(label: &str) -> &str {
    SCENARIOS
        .iter()
        .find(|s| s.0 == label)
        .map_or(label, |s| s.1)
}

fn paper(label: &str, policy: &str) -> Option<[f64; 3]> {
    let s = SCENARIOS.iter().find(|s| s.0 == label)?;
    match policy {
        BLMPC => Some(s.2),
        EXPECTED_RATE => Some(s.3),
        _ => None,
    }
}

/// The results table: per scenario and policy, found rate and the three metrics, with the
/// paper's values beside.
fn results_table(rows: &[Row]) -> Result<String> {
    let mut md = String::new();
    writeln!(
        md,
        "| Scenario | Policy | Found | Trajectory length | Measurements | Total search time (s) | Paper: length / measurements / time |"
    )?;
    writeln!(md, "|---|---|---|---|---|---|---|")?;
    for r in rows {
        let paper = paper(&r.scenario, &r.policy)
            .map_or("".to_owned(), |p| format!("{} / {} / {}", p[0], p[1], p[2]));
        writeln!(
            md,
            "| {} | {} | {:.1}% of {} | {} | {} | {} | {} |",
            scenario_title(&r.scenario),
            r.policy,
            100.0 * r.found_rate,
            r.episodes,
            fmt_stat(r.trajectory_length, 1),
            fmt_stat(r.measurements, 1),
            fmt_stat(r.search_time, 1),
            paper,
        )?;
    }
    Ok(md)
}

/// The ratios BLMPC / expected rate per scenario, and the claims of the issue checked
/// against them (empty when either policy is missing).
fn ratio_table(rows: &[Row], samples: &Samples) -> Result<(String, String)> {
    let mut md = String::new();
    writeln!(
        md,
        "| Scenario | Measurements (ours) | Search time (ours) | Measurements, found only | Search time, found only | Measurements (paper) | Search time (paper) |"
    )?;
    writeln!(md, "|---|---|---|---|---|---|---|")?;
    let mut claims = String::new();
    for (label, title, p_blmpc, p_er) in SCENARIOS {
        let key = |p: &str| (label.to_owned(), p.to_owned());
        let (Some(b), Some(e)) = (samples.get(&key(BLMPC)), samples.get(&key(EXPECTED_RATE)))
        else {
            continue;
        };
        let (m, m_ci) = ratio(&b.measurements, &e.measurements);
        let (t, t_ci) = ratio(&b.search_time, &e.search_time);
        let ((bm, bt), (em, et)) = (b.found_only(), e.found_only());
        let (fm, fm_ci) = ratio(&bm, &em);
        let (ft, ft_ci) = ratio(&bt, &et);
        writeln!(
            md,
            "| {title} | {m:.3} ± {m_ci:.3} | {t:.3} ± {t_ci:.3} | {fm:.3} ± {fm_ci:.3} | {ft:.3} ± {ft_ci:.3} | {:.3} | {:.3} |",
            p_blmpc[1] / p_er[1],
            p_blmpc[2] / p_er[2]
        )?;
        let found = rows
            .iter()
            .find(|r| r.scenario == label && r.policy == BLMPC)
            .map_or(0.0, |r| r.found_rate);
        let mark = |ok: bool| if ok { "met" } else { "NOT met" };
        writeln!(
            claims,
            "- {title}: measurements ratio {m:.3} <= 0.40: {}; search-time ratio {t:.3} <= 0.60: {}; \
             BLMPC found rate {:.1}% >= 99%: {}.",
            mark(m <= 0.40),
            mark(t <= 0.60),
            100.0 * found,
            mark(found >= 0.99)
        )?;
    }
    if claims.is_empty() {
        md.clear();
    }
    Ok((md, claims))
}

fn render_markdown(
    name: &str,
    config: &str,
    rows: &[Row],
    samples: &Samples,
    task: &str,
) -> Result<String> {
    let mut md = String::new();
    writeln!(md, "Generated by `cargo xtask {task}`, do not edit.\n")?;
    writeln!(md, "# Table I, reproduced (`{config}`)\n")?;
    let fewest = rows.iter().map(|r| r.episodes).min().unwrap_or(0);
    let most = rows.iter().map(|r| r.episodes).max().unwrap_or(0);
    let per_row = if fewest == most {
        format!("{most}")
    } else {
        format!("{fewest}–{most}")
    };
    writeln!(
        md,
        "Run `{name}`: {per_row} episodes per row; means with the half-width of their 95% \
         confidence interval (Student t). Times are simulated seconds: 1 s per step, 5 s per \
         measurement. Failed episodes (not found within `max_time`) count with the time they \
         ran. The paper averages 20 episodes and gives no intervals. Every choice behind these \
         numbers, and why some policies stay put until `max_time`: `docs/reproduction.md`.\n",
    )?;
    md.push_str(&results_table(rows)?);
    let (ratios, claims) = ratio_table(rows, samples)?;
    if !ratios.is_empty() {
        writeln!(md, "\n## BLMPC against expected rate\n")?;
        writeln!(
            md,
            "Ratios of means, BLMPC / expected-rate, with delta-method 95% half-widths, over all \
             episodes (failures counted with the time they ran) and over the episodes that found \
             the source. The paper's ratios come from its Table I.\n"
        )?;
        md.push_str(&ratios);
        writeln!(md, "\n## The claims checked\n\n{claims}")?;
    } else {
        writeln!(md)?;
    }
    let unproven: Vec<String> = samples
        .iter()
        .filter(|(_, e)| e.unproven_plans > 0)
        .map(|((s, p), e)| {
            format!(
                "{p} in {}: {} of at most {} plans (one per measurement)",
                scenario_title(s),
                e.unproven_plans,
                e.measurements.iter().sum::<f64>()
            )
        })
        .collect();
    writeln!(
        md,
        "Plans not proven optimal (the solver's node limit cut the search): {}.",
        if unproven.is_empty() {
            "none".to_owned()
        } else {
            unproven.join("; ")
        }
    )?;
    Ok(md)
}

/// The README's copy of the table, between its `<!-- table1 -->` markers.
fn readme_block(rows: &[Row], samples: &Samples) -> Result<String> {
    let mut md = String::new();
    md.push_str(&results_table(rows)?);
    let (ratios, _) = ratio_table(rows, samples)?;
    if !ratios.is_empty() {
        writeln!(md, "\nBLMPC / expected rate (95% half-widths):\n")?;
        md.push_str(&ratios);
    }
    Ok(md)
}

const README_START: &str = "<!-- table1: generated by cargo xtask table1 -->\n";
const README_END: &str = "<!-- /table1 -->";

/// `README.md` with the block between the markers replaced by `block`.
fn readme_with(ws: &Workspace, block: &str) -> Result<Vec<u8>> {
    let path = ws.root.join("README.md");
    let text = fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let (Some(a), Some(b)) = (text.find(README_START), text.find(README_END)) else {
        bail!("README.md has no {README_START:?} ... {README_END:?} markers for the table");
    };
    ensure!(a < b, "README.md's table markers are out of order");
    let head = &text[..a + README_START.len()];
    let tail = &text[b..];
    Ok(format!("{head}\n{block}\n{tail}").into_bytes())
}

fn render_csv(rows: &[Row], task: &str) -> Result<String> {
    let mut csv = String::new();
    writeln!(csv, "# Generated by cargo xtask {task}, do not edit")?;
    writeln!(
        csv,
        "scenario,policy,episodes,found_rate,trajectory_length_mean,trajectory_length_ci95,\
         measurements_mean,measurements_ci95,search_time_mean,search_time_ci95,\
         paper_trajectory_length,paper_measurements,paper_search_time"
    )?;
    for r in rows {
        let p = paper(&r.scenario, &r.policy)
            .map_or(",,".to_owned(), |p| format!("{},{},{}", p[0], p[1], p[2]));
        writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{p}",
            r.scenario,
            r.policy,
            r.episodes,
            r.found_rate,
            r.trajectory_length.mean,
            r.trajectory_length.ci95,
            r.measurements.mean,
            r.measurements.ci95,
            r.search_time.mean,
            r.search_time.ci95,
        )?;
    }
    Ok(csv)
}

/// Runs the (extended) Table I configuration and renders `docs/results/table1*.{md,csv}`.
pub(crate) fn table(ws: &Workspace, extended: bool) -> Result<Vec<Output>> {
    let (name, task) = if extended {
        ("table1-extended", "table1 --extended")
    } else {
        ("table1", "table1")
    };
    let config = format!("configs/{name}.toml");
    let scratch = ws.scratch(name)?;
    let out = scratch.to_str().context("scratch path is not UTF-8")?;
    ws.seek(&["run", &config, "--out", out, "--quiet"])?;
    let run = scratch.join(name);
    ensure!(
        run.join("summary.json").exists(),
        "{config} did not write {}: is its `name` \"{name}\"?",
        run.join("summary.json").display()
    );
    let rows = read_summary(&run.join("summary.json"))?;
    if rows.is_empty() {
        bail!("{config} produced no rows");
    }
    let samples = read_episodes(&run.join("episodes.jsonl"))?;
    let md = render_markdown(name, &config, &rows, &samples, task)?;
    let csv = render_csv(&rows, task)?;
    let mut outputs = Vec::new();
    if !extended {
        outputs.push(Output {
            path: PathBuf::from("README.md"),
            bytes: readme_with(ws, &readme_block(&rows, &samples)?)?,
        });
    }
    outputs.extend([
        Output {
            path: PathBuf::from(format!("docs/results/{name}.md")),
            bytes: md.into_bytes(),
        },
        Output {
            path: PathBuf::from(format!("docs/results/{name}.csv")),
            bytes: csv.into_bytes(),
        },
    ]);
    Ok(outputs)
}

/// Fig. 1: per scenario, episode 0 of BLMPC (red) and of expected rate (green) over the
/// mean hit-rate field, as SVG and PNG; and, for the scenario with wind, the same two
/// searches unfolding side by side as a GIF.
pub(crate) fn figure(ws: &Workspace) -> Result<Vec<Output>> {
    let scratch = ws.scratch("figure1")?;
    let mut outputs = Vec::new();
    for (label, title, _, _) in SCENARIOS {
        let mut traces = Vec::new();
        for policy in [BLMPC, EXPECTED_RATE] {
            let file = scratch.join(format!("{label}.{policy}.json"));
            let file = file
                .to_str()
                .context("scratch path is not UTF-8")?
                .to_owned();
            ws.seek(&[
                "trace",
                "configs/table1.toml",
                "--policy",
                policy,
                "--episode",
                "0",
                "--scenario",
                label,
                "--out",
                &file,
            ])?;
            traces.push(file);
        }
        let prefix = scratch.join(format!("figure1-{label}"));
        let prefix_str = prefix.to_str().context("scratch path is not UTF-8")?;
        let figure_title = format!("Fig. 1: {title}");
        ws.seek(&[
            "plot",
            &traces[0],
            &traces[1],
            "--label",
            "BLMPC (process-aware)",
            "--label",
            "Expected rate",
            "--color",
            "red",
            "--color",
            "green",
            "--title",
            &figure_title,
            "--out",
            prefix_str,
        ])?;
        for ext in ["svg", "png"] {
            let path = prefix.with_extension(ext);
            outputs.push(Output {
                path: PathBuf::from(format!("docs/results/figure1-{label}.{ext}")),
                bytes: fs::read(&path).with_context(|| format!("reading {}", path.display()))?,
            });
        }
        if label == ANIMATED {
            outputs.push(animation(ws, &scratch, label, &traces)?);
        }
    }
    Ok(outputs)
}

/// The scenario whose two searches the README shows unfolding.
const ANIMATED: &str = "with-wind";

/// The two traces of `label` animated side by side on one clock:
/// `docs/results/search-LABEL.gif`.
fn animation(ws: &Workspace, scratch: &Path, label: &str, traces: &[String]) -> Result<Output> {
    let gif = scratch.join(format!("search-{label}.gif"));
    let gif_str = gif.to_str().context("scratch path is not UTF-8")?;
    ws.seek(&[
        "animate",
        &traces[0],
        &traces[1],
        "--label",
        "BLMPC (process-aware)",
        "--label",
        "Expected rate",
        "--color",
        "red",
        "--color",
        "green",
        "--max-frames",
        "100",
        "--out",
        gif_str,
    ])?;
    Ok(Output {
        path: PathBuf::from(format!("docs/results/search-{label}.gif")),
        bytes: fs::read(&gif).with_context(|| format!("reading {}", gif.display()))?,
    })
}
