//! The parameters of [`Perseus`](crate::Perseus) (`kind = "perseus"`) and their checks.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use seek_core::ParamError;

use crate::Perseus;
use crate::choice::{DEFAULT_TIE_TOLERANCE, check_tie_tolerance};

/// How the first measurement of a simulated search is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum FirstMeasurement {
    /// From the predictive of the prior.
    #[default]
    Any,
    /// From the predictive conditioned on a hit (`z >= 1`), as the isotropic benchmark's
    /// `initial_measurement = "positive"`.
    Positive,
}

/// Which alpha vectors the solve keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Frame {
    /// A set per robot cell over the source cells: exact at the walls, each set learning
    /// from the points at its cell only.
    #[default]
    Cell,
    /// One set over the source's offset from the robot, shared by every cell (Heinonen et
    /// al. 2023): every point teaches it, plans valued as if the grid had no walls. Needs a
    /// likelihood that depends on the offset only.
    Offset,
}

impl Frame {
    pub(crate) fn is_cell(&self) -> bool {
        *self == Self::Cell
    }
}

/// Which alpha vectors a backup (`backup`) or a decision (`decision`) searches for each
/// successor belief (the offset frame).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Backup {
    /// The whole set: Perseus's backup, its cost the set's size per successor and outcome.
    #[default]
    Full,
    /// The alphas best at the belief points whose robot stands at the successor's cell
    /// (the whole set where no point stands there): a plan of the set still, so every
    /// value stays the cost of a plan, at the cost of the points per cell instead of the
    /// set's size.
    Cell,
}

impl Backup {
    fn is_full(&self) -> bool {
        *self == Self::Full
    }
}

/// How a decision picks its step (`decision`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Decision {
    /// One step ahead on the sets, `min_x' [1 + sum_z w_z V(x', b_z)]`, each successor's
    /// plans searched in the whole set.
    #[default]
    Full,
    /// One step ahead, each successor's plans searched among the alphas best at the last
    /// stage's points of its cell (offset frame only), as `backup = "cell"` searches them.
    Cell,
    /// The first step of the best plan at the belief, `argmin_i b . alpha_i` (the policy
    /// of point-based value iteration, each alpha carrying its action): in the offset
    /// frame the best of the plans whose first step stays on the grid at the robot's cell.
    /// The step is read from the plan's value (1 exactly at the cell it steps to, at least
    /// 2 at every other), so it needs `scenario.detection = 1`.
    Plan,
}

impl Decision {
    fn is_full(&self) -> bool {
        *self == Self::Full
    }

    /// The alphas a one-step decision searches for each successor (`Plan` searches none).
    pub(crate) fn searched(self) -> Backup {
        match self {
            Self::Cell => Backup::Cell,
            Self::Full | Self::Plan => Backup::Full,
        }
    }
}

/// Parameters of [`Perseus`] (`kind = "perseus"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PerseusParams {
    /// Searches simulated to collect belief points in each round, `1..=100000`; default
    /// `1000`.
    pub episodes: usize,
    /// Rounds of collecting points and solving, `1..=20`; default `2`. The first round's
    /// searches are guided by space-aware infotaxis, every later round's by the solution so
    /// far (belief expansion, as in point-based value iteration generally), so that the
    /// points come to hold the beliefs the policy itself meets.
    pub rounds: usize,
    /// Steps of one simulated search at most, `1..=100000`; default `200`.
    pub max_steps: usize,
    /// Value-iteration stages at most in each round, `1..=100000`; default `150`.
    pub stages: usize,
    /// The chance of a uniformly drawn step in the simulated searches, `[0, 1]`; default
    /// `0.1`.
    pub exploration: f64,
    /// How the simulated searches' first measurement is drawn; default `"any"`.
    pub first_measurement: FirstMeasurement,
    /// The sets' frame, `"cell"` or `"offset"`; default `"cell"`.
    #[serde(skip_serializing_if = "Frame::is_cell")]
    pub frame: Frame,
    /// The alphas a backup searches, `"full"` or `"cell"` (offset frame only); default
    /// `"full"`.
    #[serde(skip_serializing_if = "Backup::is_full")]
    pub backup: Backup,
    /// How a decision picks its step: `"full"`, one step ahead with each successor's
    /// plans searched in the whole set; `"cell"`, among the alphas best at the last
    /// stage's points of the successor's cell, as `backup = "cell"` searches them (offset
    /// frame only); or `"plan"`, the first step of the best plan at the belief (needs
    /// `scenario.detection = 1`); default `"full"`.
    #[serde(skip_serializing_if = "Decision::is_full")]
    pub decision: Decision,
    /// Whether decisions also search every plan the set's plans continue with (offset
    /// frame, `decision` `"full"` or `"plan"`); default `false`. The solve then records
    /// how each alpha was made (its step and, for each outcome, the alpha it continues
    /// with), and a decision searches the set closed under those continuations: every plan
    /// in it continues with plans in it, so a decision that takes a plan's first step can
    /// still follow that plan, and the value expected after a step is at least a step lower
    /// than before it (the walls and the initial plans aside). The solve's alphas are the same either way; the
    /// closed set is larger (11 and 19 times the set on the 9 x 9 and isotropic-19
    /// searches of `docs/results/isotropic.md`), and so is a decision's cost.
    #[serde(skip_serializing_if = "is_false")]
    pub continuations: bool,
    /// Seed of the simulated searches and of Perseus' draws; default `0`.
    pub seed: u64,
    /// Relative tolerance under which two candidates' values tie (the crate's tie rule);
    /// default `1e-12`, at most `1e-3`.
    pub tie_tolerance: f64,
    /// A file keeping the solve (relative to the working directory); default none. Read
    /// when it exists (solved with the same parameters for the same scenario, or refused
    /// with what differs), otherwise written after the solve; the decisions are the same
    /// to the bit either way. A file of one round and fewer `stages`, all else the same,
    /// is gone on from (the longer solve then written over it) or, where its values
    /// converged within them, read as it stands: the same bits as one solve of all the
    /// stages. So is a file of one round for a policy of more `rounds` (its `decision` and
    /// `tie_tolerance` free): its round is their first. A solve also writes the file while
    /// it runs (at most every ten minutes, and at the first round's end when more rounds
    /// follow), so that a stopped solve goes on from where it was written.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub solution: Option<PathBuf>,
}

impl Default for PerseusParams {
    fn default() -> Self {
        Self {
            episodes: 1000,
            rounds: 2,
            max_steps: 200,
            stages: 150,
            exploration: 0.1,
            first_measurement: FirstMeasurement::Any,
            frame: Frame::Cell,
            backup: Backup::Full,
            decision: Decision::Full,
            continuations: false,
            seed: 0,
            tie_tolerance: DEFAULT_TIE_TOLERANCE,
            solution: None,
        }
    }
}

/// Whether a flag is off (not written then).
fn is_false(flag: &bool) -> bool {
    !flag
}

/// A solution file's path names a file, and one that does not exist yet a folder that
/// does, so a solve is not lost for want of a place to write it.
fn check_solution_path(path: &std::path::Path) -> Result<(), ParamError> {
    let shown = format!("{:?}", path.display().to_string());
    if path.is_dir() || path.file_name().is_none() {
        return Err(ParamError::new(
            "solution",
            shown,
            "must name a file, not a folder",
        ));
    }
    if !path.exists() {
        let folder = path.parent().filter(|p| !p.as_os_str().is_empty());
        if folder.is_some_and(|f| !f.is_dir()) {
            return Err(ParamError::new(
                "solution",
                shown,
                "its folder does not exist (the solve would have nowhere to go)",
            ));
        }
    }
    Ok(())
}

fn in_range(name: &'static str, value: usize, lo: usize, hi: usize) -> Result<usize, ParamError> {
    if (lo..=hi).contains(&value) {
        Ok(value)
    } else {
        Err(ParamError::new(
            name,
            value,
            format!("must be in [{lo}, {hi}]"),
        ))
    }
}

impl PerseusParams {
    /// Checks the parameters.
    ///
    /// # Errors
    /// A count out of its range, `exploration` outside `[0, 1]`, a tie tolerance outside
    /// `[0, 1e-3]`, `backup` or `decision` `"cell"` outside the offset frame,
    /// `continuations` outside it or with `decision = "cell"`, or a `solution` that names
    /// a folder or a file in a folder that does not exist; the error names the key and the
    /// value.
    pub fn validate(self) -> Result<Perseus, ParamError> {
        in_range("episodes", self.episodes, 1, 100_000)?;
        in_range("rounds", self.rounds, 1, 20)?;
        in_range("max_steps", self.max_steps, 1, 100_000)?;
        in_range("stages", self.stages, 1, 100_000)?;
        if !(0.0..=1.0).contains(&self.exploration) {
            return Err(ParamError::new(
                "exploration",
                self.exploration,
                "must be in [0, 1]",
            ));
        }
        if self.backup == Backup::Cell && self.frame != Frame::Offset {
            return Err(ParamError::new(
                "backup",
                "\"cell\"",
                "needs frame = \"offset\" (the cell frame's sets are one per cell already)",
            ));
        }
        if self.decision == Decision::Cell && self.frame != Frame::Offset {
            return Err(ParamError::new(
                "decision",
                "\"cell\"",
                "needs frame = \"offset\" (the cell frame's decisions search their cell's set only already)",
            ));
        }
        if self.continuations && self.frame != Frame::Offset {
            return Err(ParamError::new(
                "continuations",
                true,
                "needs frame = \"offset\" (a cell frame's plans continue in other cells' sets)",
            ));
        }
        if self.continuations && self.decision == Decision::Cell {
            return Err(ParamError::new(
                "continuations",
                true,
                "needs decision = \"full\" or \"plan\" (decision = \"cell\" searches the solve's points' alphas only)",
            ));
        }
        if let Some(path) = &self.solution {
            check_solution_path(path)?;
        }
        let tie_tolerance = check_tie_tolerance(self.tie_tolerance)?;
        Ok(Perseus::with_params(Self {
            tie_tolerance,
            ..self
        }))
    }
}
