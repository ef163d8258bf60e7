//! Fuzzing harnesses of `seek`: each takes arbitrary bytes, feeds them to one reader or
//! numeric core, and panics only when an invariant breaks. A panic is a bug: every bad input
//! must come back as an error, never as a crash or a corrupted state.
//!
//! | harness | what it feeds | what must hold |
//! |---|---|---|
//! | [`configuration`] | bytes as a TOML configuration | an error is one line naming the file; a valid one lays out its jobs and resolved form |
//! | [`structured_configuration`] | a configuration assembled from the real keys and odd values | as [`configuration`] |
//! | [`trace`] | bytes as a `seek trace` file | no panic; a trace that loads writes back and loads again the same |
//! | [`movie`] | bytes as a `.npy` movie for `kind = "replay"` | an error is one line; a movie holds no more values than its bytes; it writes back and reads again the same |
//! | [`episodes`] | bytes as an `episodes.jsonl` | the good part is a prefix; records survive a round trip; a bad line is named within the file |
//! | [`posterior_update`] | a small model with extreme rates, durations and counts | eq. (9) and the absence update keep the posterior finite, non-negative and summing to one, or refuse and leave it unchanged |
//!
//! The libFuzzer targets in `fuzz/` call these; `tests/replay.rs` replays the corpus and the
//! regression inputs in every `cargo test`, so CI needs no fuzzer to check that found inputs
//! stay fixed. `cargo xtask fuzz --time SECONDS` runs the fuzzers (see
//! `docs/reliability.md`).

use std::sync::Arc;

use arbitrary::Unstructured;
use toml::{Table, Value};

use seek_bayes::{ObservationModel, Posterior};
use seek_core::{Cell, Grid};
use seek_field::{
    BinarySensor, ExponentialParams, PlumeParams, PoissonSensor, Sensor, TruncatedSensor,
};
use seek_runner::{Overrides, Registry};

/// The file name configuration errors must name.
const ORIGIN: &str = "fuzz.toml";

/// Largest grid side a fuzzed configuration may ask for: larger grids are valid but slow to
/// tabulate, which only slows the fuzzer down.
const MAX_SIDE: i64 = 48;

/// Whether any value under a `grid` key (or a sweep over one) asks for a side beyond
/// [`MAX_SIDE`].
fn asks_for_a_large_grid(table: &Table) -> bool {
    fn large(v: &Value) -> bool {
        match v {
            Value::Integer(i) => *i > MAX_SIDE,
            Value::Array(a) => a.iter().any(large),
            Value::Table(t) => t.values().any(large),
            _ => false,
        }
    }
    fn walk(t: &Table) -> bool {
        t.iter().any(|(k, v)| {
            ((k == "grid" || k.ends_with(".grid") || k == "scenario") && large_grid_in(k, v))
                || matches!(v, Value::Table(inner) if walk(inner))
                || matches!(v, Value::Array(a) if a.iter().any(|e| matches!(e, Value::Table(t) if walk(t))))
        })
    }
    fn large_grid_in(key: &str, v: &Value) -> bool {
        if key == "scenario" {
            // A sweep element or a table holding `grid`.
            return match v {
                Value::Table(t) => t.get("grid").is_some_and(large),
                Value::Array(a) => a.iter().any(|e| large_grid_in("scenario", e)),
                _ => false,
            };
        }
        large(v)
    }
    walk(table)
}

/// Parses and validates `bytes` as a configuration with the standard registry.
///
/// # Panics
/// When an error is not one line naming the file (`fuzz.toml`), or a valid experiment cannot list its
/// jobs or resolve itself.
pub fn configuration(bytes: &[u8]) {
    let Ok(text) = std::str::from_utf8(bytes) else {
        return;
    };
    if let Ok(table) = text.parse::<Table>() {
        if asks_for_a_large_grid(&table) {
            return;
        }
    }
    match seek_runner::parse_experiment(text, ORIGIN, Overrides::default(), &Registry::standard()) {
        Ok(experiment) => {
            let jobs = experiment.jobs();
            let expected: u64 = experiment
                .variants
                .iter()
                .map(|v| v.episodes * v.policies.len() as u64)
                .sum();
            assert_eq!(jobs.len() as u64, expected);
            let resolved = experiment.resolved();
            assert_eq!(
                seek_runner::Layout::from_resolved(&resolved).expect("a resolved layout"),
                experiment.layout()
            );
        }
        Err(e) => {
            let message = e.to_string();
            assert!(message.starts_with(ORIGIN), "{message}");
            assert!(!message.contains('\n'), "one line: {message}");
        }
    }
}

/// A value for a key, from the shapes configurations take.
#[derive(Debug)]
enum Odd {
    Int(i64),
    Small(u8),
    Float(f64),
    Word(Word),
    Bool(bool),
    Pair(i8, i8),
    FloatPair(f64, f64),
    List(Vec<u8>),
    /// A list of cells (several sources, a team's starts).
    Cells(Vec<(i8, i8)>),
}

/// The words configurations use.
#[derive(Debug, Clone, Copy)]
enum Word {
    Uniform,
    Center,
    Posterior,
    Positive,
    Sampled,
    Plume,
    Exponential,
    Poisson,
    Binary,
    Truncated,
    Bits,
    Nats,
    Exhaustive,
    Bounded,
    Exact,
    Particles,
    Auto,
    Other,
}

impl Word {
    const ALL: [Self; 18] = [
        Self::Uniform,
        Self::Center,
        Self::Posterior,
        Self::Positive,
        Self::Sampled,
        Self::Plume,
        Self::Exponential,
        Self::Poisson,
        Self::Binary,
        Self::Truncated,
        Self::Bits,
        Self::Nats,
        Self::Exhaustive,
        Self::Bounded,
        Self::Exact,
        Self::Particles,
        Self::Auto,
        Self::Other,
    ];

    fn text(self) -> &'static str {
        match self {
            Self::Uniform => "uniform",
            Self::Center => "center",
            Self::Posterior => "posterior",
            Self::Positive => "positive",
            Self::Sampled => "sampled",
            Self::Plume => "plume",
            Self::Exponential => "exponential",
            Self::Poisson => "poisson",
            Self::Binary => "binary",
            Self::Truncated => "truncated",
            Self::Bits => "bits",
            Self::Nats => "nats",
            Self::Exhaustive => "exhaustive",
            Self::Bounded => "bounded",
            Self::Exact => "exact",
            Self::Particles => "particles",
            Self::Auto => "auto",
            Self::Other => "gauss",
        }
    }
}

impl Odd {
    /// One value drawn from `u`.
    fn draw(u: &mut Unstructured<'_>) -> arbitrary::Result<Self> {
        Ok(match u.int_in_range(0..=8u8)? {
            0 => Self::Int(u.arbitrary()?),
            1 => Self::Small(u.arbitrary()?),
            2 => Self::Float(u.arbitrary()?),
            3 => Self::Word(*u.choose(&Word::ALL)?),
            4 => Self::Bool(u.arbitrary()?),
            5 => Self::Pair(u.arbitrary()?, u.arbitrary()?),
            6 => Self::FloatPair(u.arbitrary()?, u.arbitrary()?),
            7 => Self::Cells(
                (0..u.int_in_range(0..=4)?)
                    .map(|_| Ok((u.arbitrary()?, u.arbitrary()?)))
                    .collect::<arbitrary::Result<_>>()?,
            ),
            _ => Self::List(
                (0..u.int_in_range(0..=3)?)
                    .map(|_| u.arbitrary())
                    .collect::<arbitrary::Result<_>>()?,
            ),
        })
    }

    fn value(&self) -> Value {
        match self {
            Self::Int(i) => Value::Integer(*i),
            Self::Small(i) => Value::Integer(i64::from(*i)),
            Self::Float(f) => Value::Float(*f),
            Self::Word(w) => Value::String(w.text().into()),
            Self::Bool(b) => Value::Boolean(*b),
            Self::Pair(a, b) => Value::Array(vec![
                Value::Integer(i64::from(*a)),
                Value::Integer(i64::from(*b)),
            ]),
            Self::FloatPair(a, b) => Value::Array(vec![Value::Float(*a), Value::Float(*b)]),
            Self::List(v) => {
                Value::Array(v.iter().map(|&i| Value::Integer(i64::from(i))).collect())
            }
            Self::Cells(v) => Value::Array(
                v.iter()
                    .map(|&(a, b)| {
                        Value::Array(vec![
                            Value::Integer(i64::from(a)),
                            Value::Integer(i64::from(b)),
                        ])
                    })
                    .collect(),
            ),
        }
    }
}

const TOP: [&str; 4] = ["name", "episodes", "seed", "colour"];
const SCENARIO: [&str; 18] = [
    "robots",
    "team",
    "sources",
    "source_estimator",
    "particles",
    "grid",
    "source",
    "start",
    "min_start_distance",
    "connectivity",
    "move_time",
    "max_time",
    "max_steps",
    "detection",
    "stay",
    "initial_measurement",
    "label",
    "speed",
];
const FIELD: [&str; 9] = [
    "model",
    "release_rate",
    "wind_angle",
    "lifetime",
    "diffusivity",
    "wind",
    "sensor_size",
    "length",
    "gamma",
];
const SENSOR: [&str; 4] = ["model", "dt", "categories", "k"];
const KINDS: [&str; 8] = [
    "blmpc",
    "expected-rate",
    "infotaxis",
    "entrotaxis",
    "space-aware-infotaxis",
    "thompson",
    "random-walk",
    "walk",
];
const POLICY: [&str; 15] = [
    "alpha",
    "lambda",
    "kappa",
    "measurement_cost",
    "max_horizon",
    "horizon_entropy",
    "team_horizon",
    "team_max_horizon",
    "team_min_horizon",
    "team_information",
    "team_spacing",
    "solver",
    "node_limit",
    "tie_tolerance",
    "beta",
];
const SWEEP: [&str; 9] = [
    "scenario.robots",
    "scenario.sources",
    "scenario.team",
    "scenario.field.wind",
    "scenario.grid",
    "scenario.start",
    "scenario.sensor.dt",
    "policies.p0.alpha",
    "seed",
];

fn pick<'a>(u: &mut Unstructured<'_>, from: &[&'a str]) -> arbitrary::Result<&'a str> {
    Ok(from[usize::from(u.arbitrary::<u8>()?) % from.len()])
}

fn fill(u: &mut Unstructured<'_>, keys: &[&str], table: &mut Table) -> arbitrary::Result<()> {
    for _ in 0..u.int_in_range(0..=6)? {
        let key = pick(u, keys)?;
        table.insert(key.into(), Odd::draw(u)?.value());
    }
    Ok(())
}

/// Builds a configuration from the real keys of SPEC section 9 (and a few wrong ones),
/// with values of every shape, starting from a valid one so that most inputs get far
/// into validation, then feeds it to [`configuration`].
///
/// # Panics
/// As [`configuration`].
pub fn structured_configuration(bytes: &[u8]) {
    let mut u = Unstructured::new(bytes);
    let Ok(text) = assemble(&mut u) else {
        return;
    };
    configuration(text.as_bytes());
}

/// Sometimes a prior (SPEC section 13) on `release_rate` or `wind_angle`, of any shape: the
/// real names and a wrong one, ends and level counts of every sign and size, a stray key.
fn prior(u: &mut Unstructured<'_>, field: &mut Table) -> arbitrary::Result<()> {
    if !u.arbitrary::<bool>()? {
        return Ok(());
    }
    let key = pick(u, &["release_rate", "wind_angle"])?;
    let mut p = Table::new();
    let name = pick(u, &["uniform", "log-uniform", "normal"])?;
    p.insert("prior".into(), Value::String(name.into()));
    for k in ["min", "max"] {
        if u.ratio(7u8, 8)? {
            p.insert(k.into(), Odd::draw(u)?.value());
        }
    }
    if u.ratio(7u8, 8)? {
        p.insert("levels".into(), Value::Integer(u.int_in_range(-2..=70)?));
    }
    if u.ratio(1u8, 8)? {
        p.insert("mean".into(), Odd::draw(u)?.value());
    }
    field.insert(key.into(), Value::Table(p));
    Ok(())
}

fn assemble(u: &mut Unstructured<'_>) -> arbitrary::Result<String> {
    let mut doc: Table = r#"
name = "fuzz"
episodes = 3
seed = 1
[scenario]
grid = [9, 7]
[policies.p0]
kind = "expected-rate"
"#
    .parse()
    .expect("a valid base");
    fill(u, &TOP, &mut doc)?;
    let scenario = doc
        .entry("scenario")
        .or_insert_with(|| Value::Table(Table::new()));
    if let Value::Table(s) = scenario {
        fill(u, &SCENARIO, s)?;
        for (key, keys) in [("field", &FIELD[..]), ("sensor", &SENSOR[..])] {
            if u.arbitrary::<bool>()? {
                let mut t = Table::new();
                fill(u, keys, &mut t)?;
                if key == "field" {
                    prior(u, &mut t)?;
                }
                s.insert(key.into(), Value::Table(t));
            }
        }
    }
    let mut policies = Table::new();
    for i in 0..u.int_in_range(0..=2)? {
        let mut p = Table::new();
        p.insert("kind".into(), Value::String(pick(u, &KINDS)?.into()));
        fill(u, &POLICY, &mut p)?;
        policies.insert(format!("p{i}"), Value::Table(p));
    }
    if !policies.is_empty() {
        doc.insert("policies".into(), Value::Table(policies));
    }
    if u.arbitrary::<bool>()? {
        let mut sweep = Table::new();
        for _ in 0..u.int_in_range(1..=2)? {
            let values = (0..u.int_in_range(0..=3)?)
                .map(|_| Odd::draw(u).map(|o| o.value()))
                .collect::<arbitrary::Result<Vec<_>>>()?;
            sweep.insert(pick(u, &SWEEP)?.into(), Value::Array(values));
        }
        doc.insert("sweep".into(), Value::Table(sweep));
    }
    Ok(toml::to_string(&doc).unwrap_or_default())
}

/// Reads `bytes` as a `seek trace` file.
///
/// # Panics
/// When a trace that loads does not load again, the same, from its own JSON.
pub fn trace(bytes: &[u8]) {
    let Ok(trace) = serde_json::from_slice::<seek_runner::TraceFile>(bytes) else {
        return;
    };
    let again: seek_runner::TraceFile =
        serde_json::from_str(&serde_json::to_string(&trace).expect("a loaded trace writes"))
            .expect("a written trace loads");
    assert_eq!(
        serde_json::to_value(&again).ok(),
        serde_json::to_value(&trace).ok()
    );
}

/// Threshold the `movie` harness reads movies at.
const MOVIE_THRESHOLD: f64 = 0.5;

/// Movies the `movie` harness writes back: larger ones are valid but only slow it down.
const MAX_ROUND_TRIP_VALUES: usize = 1 << 16;

/// Reads `bytes` as a `.npy` movie (what `kind = "replay"` reads), thresholded at 0.5.
///
/// # Panics
/// When an error is not one line, a movie holds more values than its bytes could, or a
/// movie written back as 0s and 1s does not read back the same.
pub fn movie(bytes: &[u8]) {
    match seek_runner::registry::decode_movie(bytes, MOVIE_THRESHOLD) {
        Ok(movie) => {
            let (w, h) = movie.size();
            let values = movie.frames() * w * h;
            // Every value takes four bytes or eight (float32 and float64 only), after a header.
            assert!(
                values * 4 <= bytes.len(),
                "{values} values in {} bytes",
                bytes.len()
            );
            if values > MAX_ROUND_TRIP_VALUES {
                return;
            }
            let Ok(grid) = Grid::new(w, h) else {
                return;
            };
            let frames: Vec<Vec<f32>> = (0..movie.frames())
                .map(|k| {
                    grid.cells()
                        .map(|c| if movie.exceeds(k, c) { 1.0 } else { 0.0 })
                        .collect()
                })
                .collect();
            let written = seek_runner::registry::encode_movie(grid, &frames).expect("encodes");
            let again = seek_runner::registry::decode_movie(&written, MOVIE_THRESHOLD)
                .expect("a written movie reads back");
            assert_eq!(again, movie);
        }
        Err(message) => {
            assert!(!message.is_empty());
            assert!(!message.contains('\n'), "one line: {message}");
        }
    }
}

/// Reads `bytes` as an `episodes.jsonl` (what `--resume` and `seek merge` read).
///
/// # Panics
/// When the good part is not a prefix of whole lines, a record does not survive a round
/// trip, or a bad line is named outside the file.
pub fn episodes(bytes: &[u8]) {
    let lines = bytes.split_inclusive(|&b| b == b'\n').count();
    match seek_runner::files::parse_episodes(bytes) {
        Ok(parsed) => {
            assert!(parsed.good_len <= bytes.len());
            assert!(parsed.good_len == 0 || bytes[parsed.good_len - 1] == b'\n');
            let mut text = String::new();
            for r in &parsed.records {
                text.push_str(&serde_json::to_string(r).expect("a record writes"));
                text.push('\n');
            }
            let again = seek_runner::files::parse_episodes(text.as_bytes()).expect("reads back");
            assert_eq!(again.records, parsed.records);
            assert_eq!(again.good_len, text.len());
        }
        Err((line, message)) => {
            assert!(
                line >= 1 && line < lines,
                "line {line} of {lines}: {message}"
            );
        }
    }
}

/// One operation on the posterior.
#[derive(Debug)]
enum Op {
    /// Eq. (9) with outcome `z` at a cell.
    Update { x: u8, y: u8, z: u32 },
    /// A rare, large or extreme count.
    Extreme { x: u8, y: u8, big: bool },
    /// The absence update with a detection probability.
    Absence { x: u8, y: u8, detection: u8 },
}

/// Runs up to 40 updates and absence updates on a small grid with an extreme model (rates
/// from `1e-300` to `1e300`, durations from `1e-3` to `1e3`), checking after every one that
/// the posterior is finite, non-negative and sums to one, or that a refused operation left it
/// unchanged.
///
/// # Panics
/// When that fails.
pub fn posterior_update(bytes: &[u8]) {
    let mut u = Unstructured::new(bytes);
    let _ = run_posterior(&mut u);
}

fn run_posterior(u: &mut Unstructured<'_>) -> arbitrary::Result<()> {
    let (w, h) = (u.int_in_range(1..=12usize)?, u.int_in_range(1..=12usize)?);
    let grid = Grid::new(w, h).expect("a small grid");
    let rate = 10f64.powi(u.int_in_range(-300..=300)?);
    let dt = 10f64.powi(u.int_in_range(-3..=3)?);
    let field: Arc<dyn seek_field::Field> = if u.arbitrary::<bool>()? {
        let p = PlumeParams {
            release_rate: rate,
            lifetime: 10f64.powi(u.int_in_range(0..=6)?),
            diffusivity: 10f64.powi(u.int_in_range(-2..=2)?),
            wind: [
                f64::from(u.int_in_range(-3..=3i8)?),
                f64::from(u.int_in_range(-3..=3i8)?),
            ],
            wind_angle: 0.0,
            sensor_size: 1.0,
        };
        match p.validate() {
            Ok(f) => Arc::new(f),
            Err(_) => return Ok(()),
        }
    } else {
        let p = ExponentialParams {
            release_rate: rate,
            length: 10f64.powi(u.int_in_range(-2..=3)?),
        };
        match p.validate() {
            Ok(f) => Arc::new(f),
            Err(_) => return Ok(()),
        }
    };
    let sensor: Arc<dyn Sensor> = match u.int_in_range(0..=2u8)? {
        0 => Arc::new(PoissonSensor::new(dt).expect("dt > 0")),
        1 => Arc::new(BinarySensor::new(dt).expect("dt > 0")),
        _ => Arc::new(TruncatedSensor::new(dt, u.int_in_range(2..=6u32)?).expect("K >= 2")),
    };
    let Ok(model) = ObservationModel::new(grid, field, sensor) else {
        return Ok(());
    };
    let mut pi = Posterior::uniform(grid);
    let cell = |x: u8, y: u8| Cell::new(usize::from(x) % w, usize::from(y) % h);
    for _ in 0..40 {
        let (x, y) = (u.arbitrary()?, u.arbitrary()?);
        let op = match u.int_in_range(0..=2u8)? {
            0 => Op::Update {
                x,
                y,
                z: u.arbitrary()?,
            },
            1 => Op::Extreme {
                x,
                y,
                big: u.arbitrary()?,
            },
            _ => Op::Absence {
                x,
                y,
                detection: u.arbitrary()?,
            },
        };
        let before = pi.clone();
        let outcome = match op {
            Op::Update { x, y, z } => pi.update(&model, cell(x, y), z).map(|_| ()),
            Op::Extreme { x, y, big } => {
                let z = if big { u32::MAX } else { 1_000_000 };
                pi.update(&model, cell(x, y), z).map(|_| ())
            }
            Op::Absence { x, y, detection } => {
                pi.observe_absence(cell(x, y), f64::from(detection) / 255.0)
            }
        };
        match outcome {
            Ok(()) => {
                let probs = pi.to_vec();
                assert!(
                    probs.iter().all(|p| p.is_finite() && *p >= 0.0),
                    "{op:?}: {probs:?}"
                );
                let total: f64 = probs.iter().sum();
                assert!((total - 1.0).abs() < 1e-12, "{op:?}: total {total}");
                let entropy = pi.entropy();
                assert!(entropy.is_finite() && entropy >= 0.0, "{op:?}: {entropy}");
            }
            Err(_) => assert_eq!(pi, before, "a refused {op:?} changed the posterior"),
        }
    }
    Ok(())
}
