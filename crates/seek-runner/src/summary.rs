//! Per (scenario, policy) means and 95% confidence intervals, as CSV, JSON and Markdown.
//!
//! Means are over every episode of the row, failures included (a failed episode counts
//! with the time it ran: it stops at the first measurement or step that reaches `max_time`,
//! so its `search_time` passes `max_time` by at most one measurement `dt` or one step). `_ci95` is the half-width of the 95% confidence
//! interval of the mean, `t(0.975, n - 1) s / sqrt(n)` with `s` the sample standard
//! deviation (Student t); it is empty for fewer than two episodes. Summaries leave out
//! `wall_us`, so that they are a function of the configuration and the seed alone.

use std::fmt::Write as _;

use seek_core::math;
use serde_json::{Map, Value};

use crate::experiment::Layout;
use crate::record::EpisodeRecord;

/// The 0.975 quantile of Student's t distribution with `df` degrees of freedom (`df > 0`).
///
/// From the regularised incomplete beta function: `P(|T| > t) = I_x(df/2, 1/2)` with
/// `x = df / (df + t^2)`, inverted and polished by Newton steps on `I_x`.
#[must_use]
pub fn student_t_975(df: f64) -> f64 {
    let (a, b, p) = (df / 2.0, 0.5, 0.05);
    let mut x = puruspe::invbetai(p, a, b);
    // Newton on f(x) = I_x(a, b) - p, with f'(x) = x^(a-1) (1-x)^(b-1) / B(a, b).
    let ln_beta = puruspe::ln_gamma(a) + puruspe::ln_gamma(b) - puruspe::ln_gamma(a + b);
    for _ in 0..4 {
        if !(x > 0.0 && x < 1.0) {
            break;
        }
        let f = puruspe::betai(a, b, x) - p;
        let d = math::exp((a - 1.0) * math::ln(x) + (b - 1.0) * math::ln(1.0 - x) - ln_beta);
        if !(d > 0.0) {
            break;
        }
        let next = x - f / d;
        if !(next > 0.0 && next < 1.0) {
            break;
        }
        x = next;
    }
    (df * (1.0 - x) / x).sqrt()
}

/// A sample's mean and the half-width of its mean's 95% confidence interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stat {
    /// The mean.
    pub mean: f64,
    /// Half-width of the 95% confidence interval of the mean; `None` below two values.
    pub ci95: Option<f64>,
}

impl Stat {
    /// The statistics of `xs`; `None` if it is empty.
    #[must_use]
    pub fn of(xs: &[f64]) -> Option<Self> {
        let n = xs.len();
        if n == 0 {
            return None;
        }
        let mean = xs.iter().sum::<f64>() / n as f64;
        let ci95 = (n >= 2).then(|| {
            let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64;
            student_t_975((n - 1) as f64) * (var / n as f64).sqrt()
        });
        Some(Self { mean, ci95 })
    }
}

/// One row: a (scenario, policy) pair.
#[derive(Debug, Clone, PartialEq)]
pub struct SummaryRow {
    /// The scenario's label.
    pub scenario: String,
    /// The policy's name.
    pub policy: String,
    /// Episodes in the row.
    pub episodes: usize,
    /// Episodes that found the source.
    pub found: usize,
    /// `found / episodes`, in `[0, 1]`.
    pub found_rate: Option<f64>,
    /// Steps.
    pub trajectory_length: Option<Stat>,
    /// Steps that changed cell.
    pub moves: Option<Stat>,
    /// Measurements.
    pub measurements: Option<Stat>,
    /// Total search time, simulated seconds.
    pub search_time: Option<Stat>,
    /// Final posterior entropy, nats.
    pub final_entropy: Option<Stat>,
    /// The episodes' posterior means of the release rate, where it is estimated (SPEC
    /// section 13).
    pub release_rate_mean: Option<Stat>,
    /// The episodes' posterior means of the wind angle, where it is estimated.
    pub wind_angle_mean: Option<Stat>,
    /// A team's measurement rounds (SPEC section 14); `None` for one robot.
    pub rounds: Option<Stat>,
    /// Sources found, with several (SPEC section 15); `None` for one.
    pub sources_found: Option<Stat>,
}

/// The columns only some experiments have: the estimated source parameters (SPEC section
/// 13) and a team's rounds (section 14). Summaries without them keep their columns.
#[derive(Debug, Clone, Copy)]
struct Extras {
    source_terms: bool,
    rounds: bool,
    sources_found: bool,
}

/// The summary of an experiment's episodes.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// The experiment's name.
    pub name: String,
    /// Its master seed.
    pub seed: u64,
    /// One row per (scenario, policy), in the experiment's order.
    pub rows: Vec<SummaryRow>,
}

enum Field<'a> {
    Text(&'a str),
    Count(usize),
    Number(Option<f64>),
}

impl SummaryRow {
    fn of(scenario: &str, policy: &str, records: &[&EpisodeRecord]) -> Self {
        let stat = |f: fn(&EpisodeRecord) -> f64| {
            Stat::of(&records.iter().map(|r| f(r)).collect::<Vec<_>>())
        };
        let found = records.iter().filter(|r| r.found).count();
        let episodes = records.len();
        Self {
            scenario: scenario.to_owned(),
            policy: policy.to_owned(),
            episodes,
            found,
            found_rate: (episodes > 0).then(|| found as f64 / episodes as f64),
            trajectory_length: stat(|r| r.trajectory_length as f64),
            moves: stat(|r| r.moves as f64),
            measurements: stat(|r| r.measurements as f64),
            search_time: stat(|r| r.search_time),
            final_entropy: stat(|r| r.final_entropy),
            release_rate_mean: Stat::of(
                &records
                    .iter()
                    .filter_map(|r| r.release_rate_mean)
                    .collect::<Vec<_>>(),
            ),
            wind_angle_mean: Stat::of(
                &records
                    .iter()
                    .filter_map(|r| r.wind_angle_mean)
                    .collect::<Vec<_>>(),
            ),
            rounds: Stat::of(
                &records
                    .iter()
                    .filter_map(|r| r.rounds.map(|n| n as f64))
                    .collect::<Vec<_>>(),
            ),
            sources_found: Stat::of(
                &records
                    .iter()
                    .filter_map(|r| r.sources_found.map(|n| n as f64))
                    .collect::<Vec<_>>(),
            ),
        }
    }

    /// Whether the row has estimated source parameters.
    fn has_source_terms(&self) -> bool {
        self.release_rate_mean.is_some() || self.wind_angle_mean.is_some()
    }

    /// The columns of `summary.csv` and the keys of `summary.json`'s rows; with
    /// `source_terms`, the estimated parameters' columns too (only experiments with priors
    /// have them, so other summaries keep their columns).
    fn fields(&self, extras: Extras) -> Vec<(String, Field<'_>)> {
        let mut out = vec![
            ("scenario".to_owned(), Field::Text(&self.scenario)),
            ("policy".to_owned(), Field::Text(&self.policy)),
            ("episodes".to_owned(), Field::Count(self.episodes)),
            ("found".to_owned(), Field::Count(self.found)),
            ("found_rate".to_owned(), Field::Number(self.found_rate)),
        ];
        for (name, stat) in [
            ("trajectory_length", self.trajectory_length),
            ("moves", self.moves),
            ("measurements", self.measurements),
            ("search_time", self.search_time),
            ("final_entropy", self.final_entropy),
        ] {
            out.push((format!("{name}_mean"), Field::Number(stat.map(|s| s.mean))));
            out.push((
                format!("{name}_ci95"),
                Field::Number(stat.and_then(|s| s.ci95)),
            ));
        }
        if extras.rounds {
            out.push((
                "rounds_mean".to_owned(),
                Field::Number(self.rounds.map(|s| s.mean)),
            ));
            out.push((
                "rounds_ci95".to_owned(),
                Field::Number(self.rounds.and_then(|s| s.ci95)),
            ));
        }
        if extras.sources_found {
            out.push((
                "sources_found_mean".to_owned(),
                Field::Number(self.sources_found.map(|s| s.mean)),
            ));
            out.push((
                "sources_found_ci95".to_owned(),
                Field::Number(self.sources_found.and_then(|s| s.ci95)),
            ));
        }
        if extras.source_terms {
            for (name, stat) in [
                ("release_rate_mean", self.release_rate_mean),
                ("wind_angle_mean", self.wind_angle_mean),
            ] {
                out.push((format!("{name}_mean"), Field::Number(stat.map(|s| s.mean))));
                out.push((
                    format!("{name}_ci95"),
                    Field::Number(stat.and_then(|s| s.ci95)),
                ));
            }
        }
        out
    }
}

/// A CSV field, quoted when it must be (RFC 4180).
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_owned()
    }
}

/// `mean ± ci` for Markdown, with `decimals` decimals.
fn pm(stat: Option<Stat>, decimals: usize) -> String {
    match stat {
        None => "–".to_owned(),
        Some(Stat {
            mean,
            ci95: Some(ci),
        }) => format!("{mean:.decimals$} ± {ci:.decimals$}"),
        Some(Stat { mean, ci95: None }) => format!("{mean:.decimals$}"),
    }
}

impl Summary {
    /// The summary of `records`, one row per (scenario, policy) of `layout` in its
    /// order, a row with no records included.
    #[must_use]
    pub fn new(layout: &Layout, records: &[EpisodeRecord]) -> Self {
        let mut rows = Vec::new();
        for v in &layout.variants {
            for p in &v.policies {
                let mine: Vec<&EpisodeRecord> = records
                    .iter()
                    .filter(|r| r.scenario == v.label && r.policy == p.name)
                    .collect();
                rows.push(SummaryRow::of(&v.label, &p.name, &mine));
            }
        }
        Self {
            name: layout.name.clone(),
            seed: layout.seed,
            rows,
        }
    }

    /// Which optional columns the rows have.
    fn extras(&self) -> Extras {
        Extras {
            source_terms: self.rows.iter().any(SummaryRow::has_source_terms),
            rounds: self.rows.iter().any(|r| r.rounds.is_some()),
            sources_found: self.rows.iter().any(|r| r.sources_found.is_some()),
        }
    }

    /// `summary.csv`: a header and one line per row; numbers in full precision (shortest
    /// representation that reads back exactly), empty where undefined.
    #[must_use]
    pub fn to_csv(&self) -> String {
        let mut out = String::new();
        let empty = SummaryRow::of("", "", &[]);
        let header = empty.fields(self.extras());
        out.push_str(
            &header
                .iter()
                .map(|(k, _)| k.as_str())
                .collect::<Vec<_>>()
                .join(","),
        );
        out.push('\n');
        for row in &self.rows {
            let line: Vec<String> = row
                .fields(self.extras())
                .into_iter()
                .map(|(_, f)| match f {
                    Field::Text(s) => csv_field(s),
                    Field::Count(n) => n.to_string(),
                    Field::Number(x) => x.map(|x| x.to_string()).unwrap_or_default(),
                })
                .collect();
            out.push_str(&line.join(","));
            out.push('\n');
        }
        out
    }

    /// `summary.json`: `{"name", "seed", "rows": [...]}`, each row with the CSV's columns
    /// (`null` where undefined).
    #[must_use]
    pub fn to_json(&self) -> String {
        let rows: Vec<Value> = self
            .rows
            .iter()
            .map(|row| {
                let mut m = Map::new();
                for (k, f) in row.fields(self.extras()) {
                    let v = match f {
                        Field::Text(s) => Value::from(s),
                        Field::Count(n) => Value::from(n),
                        Field::Number(x) => x.map_or(Value::Null, Value::from),
                    };
                    m.insert(k, v);
                }
                Value::Object(m)
            })
            .collect();
        let mut top = Map::new();
        top.insert("name".into(), Value::from(self.name.as_str()));
        top.insert("seed".into(), Value::from(self.seed));
        top.insert("rows".into(), Value::Array(rows));
        let mut s = serde_json::to_string_pretty(&Value::Object(top)).expect("plain data");
        s.push('\n');
        s
    }

    /// `summary.md`: a table for people.
    #[must_use]
    pub fn to_markdown(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(out, "# {}\n", self.name);
        let _ = writeln!(
            out,
            "Seed {}. Mean ± half-width of the 95% confidence interval of the mean (Student t), over every episode, failures included (a failure counts with the time it ran, which passes max_time by at most one measurement or step).\n",
            self.seed
        );
        let extras = self.extras();
        let extra = extras.source_terms;
        out.push_str("| scenario | policy | episodes | found | trajectory length | moves | measurements | search time (s) | final entropy (nats) |");
        if extras.rounds {
            out.push_str(" rounds |");
        }
        if extras.sources_found {
            out.push_str(" sources found |");
        }
        if extra {
            out.push_str(" release rate (posterior mean) | wind angle (rad, posterior mean) |");
        }
        out.push_str("\n|---|---|---:|---:|---:|---:|---:|---:|---:|");
        out.push_str(&"---:|".repeat(
            usize::from(extras.rounds) + usize::from(extras.sources_found) + 2 * usize::from(extra),
        ));
        out.push('\n');
        for r in &self.rows {
            let found = r
                .found_rate
                .map_or("–".to_owned(), |f| format!("{:.1}%", 100.0 * f));
            let _ = write!(
                out,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                r.scenario.replace('|', "\\|"),
                r.policy,
                r.episodes,
                found,
                pm(r.trajectory_length, 1),
                pm(r.moves, 1),
                pm(r.measurements, 1),
                pm(r.search_time, 1),
                pm(r.final_entropy, 2),
            );
            if extras.rounds {
                let _ = write!(out, " {} |", pm(r.rounds, 1));
            }
            if extras.sources_found {
                let _ = write!(out, " {} |", pm(r.sources_found, 2));
            }
            if extra {
                let _ = write!(
                    out,
                    " {} | {} |",
                    pm(r.release_rate_mean, 3),
                    pm(r.wind_angle_mean, 3)
                );
            }
            out.push('\n');
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Quantiles from scipy.stats.t.ppf(0.975, df).
    #[test]
    fn student_t_quantiles_match_tables() {
        for (df, t) in [
            (1.0, 12.706_204_736_174_698),
            (2.0, 4.302_652_729_749_464),
            (4.0, 2.776_445_105_197_793),
            (9.0, 2.262_157_162_798_205),
            (30.0, 2.042_272_456_301_238),
            (199.0, 1.971_956_544_251_753),
            (1.0e6, 1.959_966_356_814_107),
        ] {
            let got = student_t_975(df);
            assert!((got - t).abs() < 1e-9 * t, "df {df}: {got} vs {t}");
        }
    }

    /// A sample worked by hand: 2, 4, 4, 4, 5, 5, 7, 9 has mean 5, sample variance 32/7;
    /// the half-width is t(0.975, 7) sqrt(32/7 / 8) = 2.364624251592784 * 0.7559289460184544
    /// = 1.7874879182362098 (numpy/scipy).
    #[test]
    fn ci_of_a_known_sample() {
        let s = Stat::of(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]).unwrap();
        assert_eq!(s.mean, 5.0);
        let expected = 2.364_624_251_592_784 * (32.0_f64 / 7.0 / 8.0).sqrt();
        assert!((s.ci95.unwrap() - expected).abs() < 1e-9, "{s:?}");
        assert!((expected - 1.787_487_918_236_209_8).abs() < 1e-12);
        assert_eq!(Stat::of(&[3.0]).unwrap().ci95, None);
        assert_eq!(Stat::of(&[]), None);
        // A constant sample has no spread.
        assert_eq!(Stat::of(&[1.0, 1.0, 1.0]).unwrap().ci95, Some(0.0));
    }

    #[test]
    fn csv_quotes_only_when_needed() {
        assert_eq!(csv_field("no-wind"), "no-wind");
        assert_eq!(csv_field("wind=[0,1]"), "\"wind=[0,1]\"");
        assert_eq!(csv_field("a\"b"), "\"a\"\"b\"");
    }
}
