//! The isotropic benchmark of SPEC section 10 (OTTO's `isotropic-19` and `isotropic-53`),
//! from `configs/otto-isotropic-19.toml` and `configs/otto-isotropic-53.toml`, beside OTTO's
//! own figures, and every other policy of the configurations (infotaxis, the tree search)
//! against space-aware infotaxis episode by episode (issue 18's claim for the tree search:
//! at least 5% fewer steps).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, ensure};

use crate::{Output, Workspace, mean_ci, read_jsonl};

/// One OTTO evaluation: mean steps to find the source and its 95% half-width, as OTTO's
/// `evaluate.py` prints them (Rao-Blackwellised episodes, conditional on finding the source),
/// and the number of episodes.
struct Otto {
    mean: f64,
    ci95: f64,
    episodes: u32,
    run: &'static str,
}

/// A policy's name and OTTO's runs of it.
type PolicyRuns = (&'static str, &'static [Otto]);

/// OTTO's figures, measured on this project's machine (see `docs/results/isotropic.md` for
/// the commits and the commands). Per case: config, case name, and per policy the runs.
const CASES: [(&str, &str, [PolicyRuns; 3]); 2] = [
    (
        "otto-isotropic-19",
        "isotropic-19",
        [
            (
                "infotaxis",
                &[
                    Otto {
                        mean: 13.774,
                        ci95: 0.211,
                        episodes: 10_000,
                        run: "OTTO main",
                    },
                    Otto {
                        mean: 13.786,
                        ci95: 0.095,
                        episodes: 50_000,
                        run: "OTTO benchmark fork",
                    },
                ],
            ),
            (
                "space-aware-infotaxis",
                &[
                    Otto {
                        mean: 13.679,
                        ci95: 0.210,
                        episodes: 10_000,
                        run: "OTTO main",
                    },
                    Otto {
                        mean: 13.591,
                        ci95: 0.093,
                        episodes: 50_000,
                        run: "OTTO benchmark fork",
                    },
                ],
            ),
            ("tree-search", &[]),
        ],
    ),
    (
        "otto-isotropic-53",
        "isotropic-53",
        [
            (
                "infotaxis",
                &[Otto {
                    mean: 37.056,
                    ci95: 0.632,
                    episodes: 10_000,
                    run: "OTTO main",
                }],
            ),
            (
                "space-aware-infotaxis",
                &[Otto {
                    mean: 34.577,
                    ci95: 0.597,
                    episodes: 10_000,
                    run: "OTTO main",
                }],
            ),
            ("tree-search", &[]),
        ],
    ),
];

/// Steps of every episode of one policy, whether it found the source, and its index.
#[derive(Default)]
struct Episodes {
    steps: Vec<f64>,
    found: Vec<bool>,
    index: Vec<u64>,
}

/// The policy every other is paired with, and the gain issue 18 asks of the tree search.
const BASELINE: &str = "space-aware-infotaxis";
const GAIN: f64 = 0.05;

/// The paired differences `steps(policy) - steps(baseline)` over the episodes both ran
/// (the same sources and first hits: per-episode seeds depend on scenario and index).
fn paired(policy: &Episodes, baseline: &Episodes) -> Vec<f64> {
    let base: BTreeMap<u64, f64> = baseline
        .index
        .iter()
        .copied()
        .zip(baseline.steps.iter().copied())
        .collect();
    policy
        .index
        .iter()
        .zip(&policy.steps)
        .filter_map(|(i, s)| base.get(i).map(|b| s - b))
        .collect()
}

fn read(path: &Path) -> Result<BTreeMap<String, Episodes>> {
    let mut out: BTreeMap<String, Episodes> = BTreeMap::new();
    for e in read_jsonl(path)? {
        let policy = e["policy"]
            .as_str()
            .context("episode without policy")?
            .to_owned();
        let steps = e["trajectory_length"]
            .as_f64()
            .context("episode without trajectory_length")?;
        let found = e["found"].as_bool().context("episode without found")?;
        let index = e["episode"].as_u64().context("episode without episode")?;
        let entry = out.entry(policy).or_default();
        entry.steps.push(steps);
        entry.found.push(found);
        entry.index.push(index);
    }
    Ok(out)
}

/// Runs both isotropic configurations and renders `docs/results/isotropic-steps.{md,csv}`.
pub(crate) fn isotropic(ws: &Workspace) -> Result<Vec<Output>> {
    let scratch = ws.scratch("isotropic")?;
    let out = scratch.to_str().context("scratch path is not UTF-8")?;
    let mut md = String::new();
    let mut csv = String::new();
    writeln!(md, "Generated by `cargo xtask isotropic`, do not edit.\n")?;
    writeln!(md, "# Isotropic benchmark: mean steps to find the source\n")?;
    writeln!(
        md,
        "`seek`: `configs/otto-isotropic-19.toml` and `configs/otto-isotropic-53.toml` run by \
         `seek run`, one source drawn from the belief per episode. Mean steps over the episodes \
         that found the source (the quantity OTTO reports), and over all episodes with failures \
         counted at the step cap; 95% half-widths `1.96 sd / sqrt(n)`. OTTO: its own \
         `evaluate.py` on this machine (conditional on finding the source). `z`: the difference \
         of the two means over its standard error. Protocol, OTTO versions and commands: \
         `docs/results/isotropic.md`.\n"
    )?;
    writeln!(
        md,
        "| case | policy | episodes | found | seek, found episodes | seek, all episodes | OTTO | z |"
    )?;
    writeln!(md, "|---|---|---:|---:|---:|---:|---|---|")?;
    writeln!(csv, "# Generated by cargo xtask isotropic, do not edit")?;
    writeln!(
        csv,
        "case,policy,episodes,found_rate,steps_found_mean,steps_found_ci95,steps_all_mean,\
         steps_all_ci95,otto_run,otto_episodes,otto_mean,otto_ci95"
    )?;
    let mut pairs = String::new();
    for (config, case, policies) in CASES {
        let path = format!("configs/{config}.toml");
        ws.seek(&["run", &path, "--out", out, "--quiet"])?;
        let episodes = read(&scratch.join(config).join("episodes.jsonl"))?;
        let baseline = episodes
            .get(BASELINE)
            .with_context(|| format!("{path} has no policy {BASELINE:?}"))?;
        for (policy, otto) in policies {
            let e = episodes
                .get(policy)
                .with_context(|| format!("{path} has no policy {policy:?}"))?;
            ensure!(!e.steps.is_empty(), "{path}: no episodes of {policy}");
            let found_steps: Vec<f64> = e
                .steps
                .iter()
                .zip(&e.found)
                .filter(|(_, f)| **f)
                .map(|(s, _)| *s)
                .collect();
            let n = e.steps.len();
            let found_rate = found_steps.len() as f64 / n as f64;
            let (fm, fci) = mean_ci(&found_steps);
            let (am, aci) = mean_ci(&e.steps);
            let versus = otto
                .iter()
                .map(|o| {
                    let z = (fm - o.mean) / ((fci / 1.96).powi(2) + (o.ci95 / 1.96).powi(2)).sqrt();
                    (
                        format!(
                            "{:.2} ± {:.2} ({}, {} episodes)",
                            o.mean, o.ci95, o.run, o.episodes
                        ),
                        format!("{z:+.1}"),
                    )
                })
                .collect::<Vec<_>>();
            let (otto_text, z_text) = if versus.is_empty() {
                ("not in OTTO".to_owned(), String::new())
            } else {
                (
                    versus
                        .iter()
                        .map(|v| v.0.as_str())
                        .collect::<Vec<_>>()
                        .join("<br>"),
                    versus
                        .iter()
                        .map(|v| v.1.as_str())
                        .collect::<Vec<_>>()
                        .join("<br>"),
                )
            };
            writeln!(
                md,
                "| {case} | {policy} | {n} | {:.2}% | {fm:.2} ± {fci:.2} | {am:.2} ± {aci:.2} | {otto_text} | {z_text} |",
                100.0 * found_rate,
            )?;
            for o in otto {
                writeln!(
                    csv,
                    "{case},{policy},{n},{found_rate},{fm},{fci},{am},{aci},{},{},{},{}",
                    o.run, o.episodes, o.mean, o.ci95
                )?;
            }
            if otto.is_empty() {
                writeln!(
                    csv,
                    "{case},{policy},{n},{found_rate},{fm},{fci},{am},{aci},,,,"
                )?;
            }
            if policy == BASELINE {
                continue;
            }
            let diff = paired(e, baseline);
            ensure!(
                diff.len() == n,
                "{path}: {policy} has episodes {BASELINE} has not"
            );
            let (dm, dci) = mean_ci(&diff);
            let (bm, bci) = mean_ci(&baseline.steps);
            let met = am <= (1.0 - GAIN) * bm && am + aci < bm - bci;
            writeln!(
                pairs,
                "| {case} | {policy} | {am:.2} ± {aci:.2} | {bm:.2} ± {bci:.2} | {dm:+.2} ± {dci:.2} | {:+.1}% | {} |",
                100.0 * dm / bm,
                if met { "met" } else { "NOT met" }
            )?;
        }
    }
    writeln!(
        md,
        "\n## Against space-aware infotaxis, episode by episode\n"
    )?;
    writeln!(
        md,
        "Every policy of a case meets the same sources and first hits, so the difference of \
         steps per episode (all episodes, failures at the step cap) has a smaller interval \
         than either mean. Issue 18 asks at least {:.0}% fewer mean steps than space-aware \
         infotaxis with the two 95% intervals apart. How far these policies are from the \
         optimum where it can be solved: `docs/results/isotropic.md`.\n",
        100.0 * GAIN
    )?;
    writeln!(
        md,
        "| case | policy | its mean steps | space-aware infotaxis | paired difference | relative | at least {:.0}% fewer, intervals apart |",
        100.0 * GAIN
    )?;
    writeln!(md, "|---|---|---:|---:|---:|---:|---|")?;
    md.push_str(&pairs);
    Ok(vec![
        Output {
            path: PathBuf::from("docs/results/isotropic-steps.md"),
            bytes: md.into_bytes(),
        },
        Output {
            path: PathBuf::from("docs/results/isotropic-steps.csv"),
            bytes: csv.into_bytes(),
        },
    ])
}
