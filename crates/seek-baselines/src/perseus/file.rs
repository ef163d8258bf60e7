//! A solve kept in a file (`solution = "path"`), so that a run, a trace or a rerun of the
//! same policy and scenario reads it instead of solving again.
//!
//! The file is JSON: the parameters that shape the solve, the scenario it was solved for
//! (grid, start, detection, outcomes, and an FNV-1a hash of the likelihood table's bits),
//! the solve's figures, and the alpha vectors as little-endian doubles in base64 (one
//! string per robot cell in the cell frame, one for the shared set in the offset frame,
//! with the decisions' per-cell lists), and from version 2 where the stages stand (whether
//! the values converged, a hash of the belief points and, in the offset frame, each
//! point's best alpha and value and the calm stages at the end), from which a policy of
//! more stages goes on; in a checkpoint of a later round (`perseus/rounds.rs`), also the
//! round, its stages run and the points of every round after the first. Scalars are
//! written as Rust prints a double (the shortest text that reads back to the same bits)
//! and read back with Rust's correctly rounded parser, so a read solution is the solved
//! one to the bit, and every decision on it the same. The tables and initial plans are
//! rebuilt from the model, as the solve builds them, and the file's are checked against
//! them.

use std::io::Write;
use std::path::Path;

use base64::Engine;
use base64::engine::general_purpose::STANDARD as BASE64;
use serde::{Deserialize, Serialize};

use seek_policy::SearchState;

use super::{Solution, fnv1a};
use crate::PerseusParams;
use crate::perseus_offset::Progress;

/// The `format` field of every solution file.
const FORMAT: &str = "seek-perseus-solution";

/// The layout's version; a file of another is refused, but for version 1 (before the
/// solve's progress was kept), which is read as it stands and cannot be gone on from.
const VERSION: u32 = 2;

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SolutionFile {
    format: String,
    version: u32,
    /// The parameters, without `solution`.
    params: PerseusParams,
    grid: [usize; 2],
    start: [usize; 2],
    detection: String,
    outcomes: usize,
    /// FNV-1a (64 bits) of the likelihood table's doubles, little-endian, 16 hex digits.
    likelihood_hash: String,
    belief_points: usize,
    stages: usize,
    start_value: String,
    stage_values: Vec<String>,
    /// Whether the stages stopped because the values converged (from version 2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    converged: Option<bool>,
    /// FNV-1a (64 bits) of the belief points' cells and bits, 16 hex digits (from version 2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    points_hash: Option<String>,
    sets: Sets,
    /// Where a solve of several rounds was stopped in a later round: a checkpoint's, absent
    /// from a finished solve's file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    later: Option<LaterFile>,
}

/// [`Later`] in the file: the round and its stages run, each later point's robot cell and
/// belief (doubles in base64, one belief after another), and the later searches' first
/// points (indices among all points).
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct LaterFile {
    round: usize,
    stage: usize,
    cells: Vec<usize>,
    beliefs: String,
    firsts: Vec<usize>,
}

/// Where a solve of several rounds stands in a later round: `round` (from 0) has run
/// `stage` stages, on the first round's points (drawn again when going on) and `points`,
/// those of every round after the first, drawn under sets no longer held; `firsts` are
/// their searches' first points, as indices among all points.
#[derive(Debug)]
pub(crate) struct Later<P> {
    pub(crate) round: usize,
    pub(crate) stage: usize,
    pub(crate) points: P,
    pub(crate) firsts: Vec<usize>,
}

/// A later round's place as the solve holds it, its points borrowed.
pub(crate) type LaterRef<'a> = Later<&'a [(usize, Vec<f64>)]>;

/// A later round's place as read from a file.
pub(crate) type LaterOwned = Later<Vec<(usize, Vec<f64>)>>;

#[derive(Debug, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
enum Sets {
    /// Each robot cell's alpha vectors, concatenated, in cell order.
    Cell { alphas: Vec<String> },
    /// The shared set, concatenated, and for each robot cell the alphas a restricted
    /// decision searches.
    Offset {
        alphas: String,
        by_cell: Vec<Vec<usize>>,
        /// Where the stages stand (from version 2).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        progress: Option<ProgressFile>,
        /// The plans behind the set, with `continuations = true`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        plans: Option<PlansFile>,
    },
}

/// [`Plans`](crate::perseus_offset::Plans) in the file, each list in base64: the made
/// plans' steps (a signed byte `dx`, then `dy`, per plan), their continuations
/// (little-endian `u32` node indices, one per outcome per plan) and the node of each alpha
/// of the set (the same).
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlansFile {
    steps: String,
    next: String,
    of_set: String,
}

/// [`Progress`] in the file: each point's best alpha (little-endian `u32`s in base64) and
/// value (doubles), and the calm stages at the end.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ProgressFile {
    best: String,
    value: String,
    calm: usize,
}

/// What a solution file holds for a policy.
pub(crate) enum Kept {
    /// The policy's solution.
    Whole(Solution),
    /// A solve of one round and fewer stages or rounds, to go on from (the policy asks for
    /// more).
    Fewer(Solution),
    /// The policy's solve, stopped in a later round, to go on from there.
    Later(Solution, LaterOwned),
}

/// Reads the solution at `path` for `params` and the scenario of `state`: the policy's
/// own, or one of one round to go on from, of fewer stages (a solve that converged within
/// them is the policy's own when it asks for one round: more stages would stop where it
/// did) or of the same or fewer stages when the policy asks for more rounds.
///
/// # Errors
/// A file that cannot be read or is not a solution file of this version, one solved with
/// other parameters (the first that differs named, with both values; more stages than the
/// policy's, or fewer stages or rounds in a file of more than one round or that keeps no
/// progress) or for another scenario; every message starts with the key and the path.
pub(crate) fn read(
    path: &Path,
    params: &PerseusParams,
    state: &SearchState<'_>,
) -> Result<Kept, String> {
    let at = |what: String| {
        format!(
            "perseus: solution = {:?}: {what}",
            path.display().to_string()
        )
    };
    let text = std::fs::read_to_string(path).map_err(|e| at(format!("cannot be read: {e}")))?;
    let file: SolutionFile = serde_json::from_str(&text)
        .map_err(|e| at(format!("is not a Perseus solution file: {e}")))?;
    if file.format != FORMAT || !(1..=VERSION).contains(&file.version) {
        return Err(at(format!(
            "is a {:?} file of version {}, not a {FORMAT:?} file of version {VERSION}",
            file.format, file.version
        )));
    }
    // One round of fewer stages, or of no more stages when the policy asks for more rounds,
    // all else the same: a solve to go on from. Its one round was guided by space-aware
    // infotaxis, so `decision` and `tie_tolerance` did not shape it.
    let one_round = file.params.rounds == 1;
    let as_asked = |stages| PerseusParams {
        stages,
        rounds: params.rounds,
        decision: params.decision,
        continuations: params.continuations,
        tie_tolerance: params.tie_tolerance,
        ..file.params.clone()
    };
    let more_rounds = params.rounds > 1 && file.params.stages <= params.stages;
    let fewer = one_round
        && (file.params.stages < params.stages || more_rounds)
        && first_difference(&as_asked(params.stages), params).is_none();
    if fewer && file.version < 2 {
        let (was, is) = if params.rounds > 1 {
            ("rounds = 1, ", format!("rounds = {}, ", params.rounds))
        } else {
            ("", String::new())
        };
        return Err(at(format!(
            "was solved with {was}stages = {} by an older version, whose files keep nothing to go on from to this policy's {is}stages = {} (remove the file to solve again, or name another)",
            file.params.stages, params.stages
        )));
    }
    // A file of one round differs from a policy of more by what else differs.
    let compared = if one_round && params.rounds > 1 {
        as_asked(file.params.stages)
    } else {
        file.params.clone()
    };
    if let Some((key, was, is)) = first_difference(&compared, params).filter(|_| !fewer) {
        let asks_more = match key {
            "stages" => params.stages > file.params.stages,
            "rounds" => params.rounds > file.params.rounds,
            _ => false,
        };
        let why = if file.later.is_some() {
            "; a solve stopped in a later round goes on only as the policy it was stopped in"
        } else if asks_more && file.params.rounds > 1 {
            "; only a solve of one round goes on to more stages or rounds"
        } else {
            ""
        };
        return Err(at(format!(
            "was solved with {key} = {was}, this policy has {key} = {is}{why} (remove the file to solve again, or name another)"
        )));
    }
    let mut solution = Solution::unsolved(params, state).map_err(at)?;
    let grid = [solution.grid.width(), solution.grid.height()];
    let start = [solution.start.x, solution.start.y];
    let scenario = [
        ("grid", format!("{:?}", file.grid), format!("{grid:?}")),
        ("start", format!("{:?}", file.start), format!("{start:?}")),
        (
            "detection",
            file.detection.clone(),
            solution.detection.to_string(),
        ),
        (
            "outcomes",
            file.outcomes.to_string(),
            solution.outcomes.to_string(),
        ),
        (
            "the likelihood (its hash)",
            file.likelihood_hash.clone(),
            likelihood_hash(&solution),
        ),
    ];
    if let Some((what, was, is)) = scenario.into_iter().find(|(_, was, is)| was != is) {
        return Err(at(format!(
            "was solved for another scenario: {what} {was}, this one's {is}"
        )));
    }
    let number = |text: &str| {
        text.parse::<f64>()
            .map_err(|e| at(format!("holds {text:?} where a number belongs: {e}")))
    };
    solution.belief_points = file.belief_points;
    solution.stages = file.stages;
    solution.converged = file.converged.unwrap_or(false);
    if let Some(hash) = &file.points_hash {
        solution.points_hash = u64::from_str_radix(hash, 16)
            .map_err(|e| at(format!("holds {hash:?} where a hash belongs: {e}")))?;
    }
    solution.start_value = number(&file.start_value)?;
    solution.stage_values = file
        .stage_values
        .iter()
        .map(|v| number(v))
        .collect::<Result<_, _>>()?;
    let n = solution.grid.len();
    match (file.sets, solution.offset.as_mut()) {
        (Sets::Cell { alphas }, None) => {
            if alphas.len() != n {
                return Err(at(format!(
                    "holds the sets of {} cells, the grid has {n}",
                    alphas.len()
                )));
            }
            solution.alphas = alphas
                .iter()
                .map(|a| match doubles(a) {
                    Ok(set) if !set.is_empty() && set.len() % n == 0 => Ok(set),
                    Ok(set) => Err(format!(
                        "a cell's set of {} values is not whole vectors of {n} cells",
                        set.len()
                    )),
                    Err(e) => Err(e),
                })
                .collect::<Result<_, _>>()
                .map_err(at)?;
        }
        (
            Sets::Offset {
                alphas,
                by_cell,
                progress,
                plans,
            },
            Some(sets),
        ) => {
            let progress = match progress {
                Some(p) => progress_of(&p, file.belief_points).map_err(at)?,
                None => Progress::default(),
            };
            sets.restore(doubles(&alphas).map_err(at)?, by_cell, progress)
                .map_err(at)?;
            match (params.continuations, plans) {
                (false, _) => {}
                (true, None) => {
                    return Err(at(
                        "keeps no plans behind its set (it was solved with continuations = false), and this policy has continuations = true (remove the file to solve again, or name another)"
                            .into(),
                    ));
                }
                (true, Some(plans)) => {
                    let (steps, next, of_set) = plans_of(&plans).map_err(at)?;
                    sets.restore_plans(steps, next, of_set).map_err(at)?;
                }
            }
        }
        _ => unreachable!("the frame is one of the parameters compared"),
    }
    if let Some(later) = file.later {
        let later = later_of(later, n).map_err(at)?;
        return Ok(Kept::Later(solution, later));
    }
    Ok(if fewer && (params.rounds > 1 || !solution.converged()) {
        Kept::Fewer(solution)
    } else {
        Kept::Whole(solution)
    })
}

/// What going on from `solution`, read from `path`, does for `params` (said on the
/// standard error).
pub(crate) fn going_on(path: &Path, solution: &Solution, params: &PerseusParams) -> String {
    let (done, to) = (solution.stages, params.stages);
    let from = if solution.converged() {
        format!("its one round, converged at {done} stages,")
    } else {
        format!("its one round of {done} stages")
    };
    let to = match params.rounds {
        1 => format!("{to} stages"),
        r => format!("{r} rounds of up to {to} stages"),
    };
    format!(
        "perseus: solution = {:?}: going on from {from} to {to}",
        path.display().to_string()
    )
}

/// What going on from `later`, a solve stopped in a later round read from `path`, does for
/// `params` (said on the standard error).
pub(crate) fn going_on_later(path: &Path, later: &LaterOwned, params: &PerseusParams) -> String {
    format!(
        "perseus: solution = {:?}: going on from round {} of {}, stopped after {} of at most {} stages",
        path.display().to_string(),
        later.round + 1,
        params.rounds,
        later.stage,
        params.stages
    )
}

/// The file's later round, its beliefs of `n` cells each.
fn later_of(file: LaterFile, n: usize) -> Result<LaterOwned, String> {
    let beliefs = doubles(&file.beliefs)?;
    if beliefs.len() != file.cells.len() * n || file.cells.iter().any(|&x| x >= n) {
        return Err(format!(
            "its later round holds {} beliefs' values and {} robot cells, on a grid of {n} cells",
            beliefs.len(),
            file.cells.len()
        ));
    }
    if file.round == 0 || !file.firsts.windows(2).all(|w| w[0] < w[1]) {
        return Err(format!(
            "its later round ({}) or its searches' first points are not in order",
            file.round
        ));
    }
    let points = file
        .cells
        .into_iter()
        .zip(beliefs.chunks_exact(n.max(1)).map(<[f64]>::to_vec))
        .collect();
    Ok(Later {
        round: file.round,
        stage: file.stage,
        points,
        firsts: file.firsts,
    })
}

/// The file's progress, one best alpha and value per belief point.
fn progress_of(file: &ProgressFile, points: usize) -> Result<Progress, String> {
    let best = BASE64
        .decode(&file.best)
        .map_err(|e| format!("its points' best alphas are not base64: {e}"))?;
    let value = doubles(&file.value)?;
    if best.len() != 4 * points || value.len() != points {
        return Err(format!(
            "its progress holds {} best alphas and {} values for {points} belief points",
            best.len() / 4,
            value.len()
        ));
    }
    let bests = best
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes(c.try_into().expect("chunks of 4")) as usize)
        .zip(value)
        .collect();
    Ok(Progress {
        bests,
        calm: file.calm,
    })
}

/// The plans' steps, continuations and the set's nodes read from their base64.
fn plans_of(file: &PlansFile) -> Result<PlanParts, String> {
    let bytes = |what: &str, text: &str| {
        BASE64
            .decode(text)
            .map_err(|e| format!("its plans' {what} are not base64: {e}"))
    };
    let steps = bytes("steps", &file.steps)?;
    if steps.len() % 2 != 0 {
        return Err(format!(
            "its plans' steps are {} bytes, not pairs",
            steps.len()
        ));
    }
    let indices = |what: &str, text: &str| -> Result<Vec<u32>, String> {
        let raw = bytes(what, text)?;
        if raw.len() % 4 != 0 {
            return Err(format!(
                "its plans' {what} are {} bytes, not 4-byte indices",
                raw.len()
            ));
        }
        Ok(raw
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes(c.try_into().expect("chunks of 4")))
            .collect())
    };
    let steps = steps
        .chunks_exact(2)
        .map(|p| (i8::from_le_bytes([p[0]]), i8::from_le_bytes([p[1]])))
        .collect();
    Ok((
        steps,
        indices("continuations", &file.next)?,
        indices("alphas' nodes", &file.of_set)?,
    ))
}

/// The made plans' steps, their continuations and the set's nodes.
type PlanParts = (Vec<(i8, i8)>, Vec<u32>, Vec<u32>);

/// Indices as little-endian `u32` bytes.
fn indices_bytes(indices: &[u32]) -> Vec<u8> {
    indices.iter().flat_map(|i| i.to_le_bytes()).collect()
}

/// Writes `solution`, solved with `params`, to `path`: to a temporary file beside it, then
/// renamed over it, so that a reader (another shard of the run) never sees half a file.
///
/// # Errors
/// The file cannot be written or renamed; the message names the key and the path.
pub(crate) fn write(
    solution: &Solution,
    path: &Path,
    params: &PerseusParams,
) -> Result<(), String> {
    write_later(solution, path, params, None)
}

/// [`write`], with where a solve of several rounds stands in a later round (a checkpoint).
///
/// # Errors
/// As [`write`].
pub(crate) fn write_later(
    solution: &Solution,
    path: &Path,
    params: &PerseusParams,
    later: Option<&LaterRef<'_>>,
) -> Result<(), String> {
    let at = |what: String| {
        format!(
            "perseus: solution = {:?}: {what}",
            path.display().to_string()
        )
    };
    let sets = match &solution.offset {
        None => Sets::Cell {
            alphas: solution.alphas.iter().map(|a| base64(a)).collect(),
        },
        Some(sets) => {
            let (alphas, by_cell, progress) = sets.kept();
            let plans = sets.plans().map(|plans| PlansFile {
                steps: BASE64.encode(
                    plans
                        .steps()
                        .iter()
                        .flat_map(|&(dx, dy)| [dx.to_le_bytes()[0], dy.to_le_bytes()[0]])
                        .collect::<Vec<u8>>(),
                ),
                next: BASE64.encode(indices_bytes(plans.next())),
                of_set: BASE64.encode(indices_bytes(plans.of_set())),
            });
            let best: Vec<u8> = progress
                .bests
                .iter()
                .flat_map(|&(i, _)| (i as u32).to_le_bytes())
                .collect();
            let value: Vec<f64> = progress.bests.iter().map(|&(_, v)| v).collect();
            Sets::Offset {
                alphas: base64(alphas),
                by_cell: by_cell.to_vec(),
                progress: Some(ProgressFile {
                    best: BASE64.encode(best),
                    value: base64(&value),
                    calm: progress.calm,
                }),
                plans,
            }
        }
    };
    let file = SolutionFile {
        format: FORMAT.into(),
        version: VERSION,
        params: PerseusParams {
            solution: None,
            ..params.clone()
        },
        grid: [solution.grid.width(), solution.grid.height()],
        start: [solution.start.x, solution.start.y],
        detection: solution.detection.to_string(),
        outcomes: solution.outcomes,
        likelihood_hash: likelihood_hash(solution),
        belief_points: solution.belief_points,
        stages: solution.stages,
        start_value: solution.start_value.to_string(),
        stage_values: solution.stage_values.iter().map(f64::to_string).collect(),
        converged: Some(solution.converged()),
        points_hash: Some(format!("{:016x}", solution.points_hash)),
        sets,
        later: later.map(|l| LaterFile {
            round: l.round,
            stage: l.stage,
            cells: l.points.iter().map(|(x, _)| *x).collect(),
            beliefs: base64(
                &l.points
                    .iter()
                    .flat_map(|(_, b)| b.iter().copied())
                    .collect::<Vec<_>>(),
            ),
            firsts: l.firsts.clone(),
        }),
    };
    let name = path
        .file_name()
        .ok_or_else(|| at("names no file".into()))?
        .to_string_lossy();
    let temporary = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    let written = std::fs::File::create(&temporary).and_then(|f| {
        let mut out = std::io::BufWriter::new(f);
        serde_json::to_writer(&mut out, &file).map_err(std::io::Error::other)?;
        out.write_all(b"\n")?;
        out.into_inner().map_err(|e| e.into_error())?.sync_all()
    });
    let renamed = written.and_then(|()| std::fs::rename(&temporary, path));
    renamed.map_err(|e| {
        let _ = std::fs::remove_file(&temporary);
        at(format!("cannot be written: {e}"))
    })
}

/// The first parameter that shapes the solve and differs between `was` and `is`, with both
/// values as TOML writes them. `decision` and `tie_tolerance` shape it only from a second
/// round on, where the solution so far guides the searches.
fn first_difference(
    was: &PerseusParams,
    is: &PerseusParams,
) -> Option<(&'static str, String, String)> {
    let guided = was.rounds > 1 || is.rounds > 1;
    shaping(was)
        .into_iter()
        .zip(shaping(is))
        .find(|((key, a), (_, b))| a != b && (guided || !GUIDED_ONLY.contains(key)))
        .map(|((key, a), (_, b))| (key, a, b))
}

/// The parameters that shape the solve only where the solution guides the searches.
const GUIDED_ONLY: [&str; 3] = ["decision", "continuations", "tie_tolerance"];

/// Every parameter that can shape the solve, named, its value as TOML writes it.
fn shaping(p: &PerseusParams) -> [(&'static str, String); 12] {
    [
        ("episodes", p.episodes.to_string()),
        ("rounds", p.rounds.to_string()),
        ("max_steps", p.max_steps.to_string()),
        ("stages", p.stages.to_string()),
        ("exploration", p.exploration.to_string()),
        ("first_measurement", text(&p.first_measurement)),
        ("frame", text(&p.frame)),
        ("backup", text(&p.backup)),
        ("seed", p.seed.to_string()),
        ("decision", text(&p.decision)),
        ("continuations", p.continuations.to_string()),
        ("tie_tolerance", p.tie_tolerance.to_string()),
    ]
}

/// A choice as TOML writes it (`"offset"`).
fn text<T: Serialize>(choice: &T) -> String {
    serde_json::to_string(choice).unwrap_or_else(|e| e.to_string())
}

/// FNV-1a (64 bits) of the solve's likelihood table (the cell frame's, or the offset
/// frame's), each double's bits little-endian, as 16 hex digits.
fn likelihood_hash(solution: &Solution) -> String {
    let table = match &solution.offset {
        Some(sets) => sets.likelihood(),
        None => &solution.likelihood,
    };
    let hash = fnv1a(table.iter().flat_map(|v| v.to_bits().to_le_bytes()));
    format!("{hash:016x}")
}

fn base64(values: &[f64]) -> String {
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    BASE64.encode(bytes)
}

fn doubles(text: &str) -> Result<Vec<f64>, String> {
    let bytes = BASE64
        .decode(text)
        .map_err(|e| format!("its alphas are not base64: {e}"))?;
    if bytes.len() % 8 != 0 {
        return Err(format!(
            "its alphas hold {} bytes, not whole doubles",
            bytes.len()
        ));
    }
    Ok(bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("chunks of 8")))
        .collect())
}
