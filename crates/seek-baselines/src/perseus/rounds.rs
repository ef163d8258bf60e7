//! A solve's rounds, and what it keeps of them while it runs. With `solution = "path"` a
//! solve writes its file as it goes, as well as at its end: at a stage's end once
//! [`Checkpoints::EVERY`] has passed since the solve began or last wrote, and at the first
//! round's end when more rounds follow. In the first round the file is that of a solve of
//! one round of the stages so far; in a later round it is the policy's, with the round
//! and its stages run and the belief points of every round after the first (drawn under
//! sets the file no longer holds). A policy goes on from either to the bit
//! (`docs/design.md`, "A long solve keeps its rounds as it goes"), so a solve stopped by a
//! crash, a kill or a job's time limit loses at most the stages since the last write.

use std::path::Path;
use std::time::{Duration, Instant};

use seek_policy::SearchState;

use super::file::{Later, LaterOwned, LaterRef};
use super::log::SolveLog;
use super::{Solution, file};
use crate::perseus_offset::Stages;
use crate::perseus_points::{Guide, collect_beliefs, points_hash};
use crate::{PerseusParams, SpaceAwareInfotaxis};

/// What keeps a checkpoint: the solution, with the parameters of the solve it stands for
/// and, in a later round, where it stands there.
type Write<'a> = Box<dyn FnMut(&Solution, &PerseusParams, Option<&LaterRef<'_>>) + 'a>;

/// Where a solve writes its progress, and when.
pub(crate) struct Checkpoints<'a> {
    every: Duration,
    last: Instant,
    write: Write<'a>,
}

impl<'a> Checkpoints<'a> {
    /// The least time between two writes (but for the one at the first round's end).
    pub(crate) const EVERY: Duration = Duration::from_secs(600);

    /// Writes to `path`; a write that fails is said on the standard error and the solve
    /// goes on, to be written at its end.
    pub(crate) fn to_file(path: &'a Path) -> Self {
        Self::every(
            Self::EVERY,
            Box::new(move |solution, params, later| {
                if let Err(e) = file::write_later(solution, path, params, later) {
                    eprintln!("{e}; the solve goes on, to be written when it ends");
                }
            }),
        )
    }

    fn every(every: Duration, write: Write<'a>) -> Self {
        Self {
            every,
            last: Instant::now(),
            write,
        }
    }

    fn due(&self) -> bool {
        self.last.elapsed() >= self.every
    }

    /// Writes `solution`, whose one round has run `stages` of `params`' stages (all of
    /// them, or up to where it converged, at the round's end), as a solve of one round of
    /// `stages` stages: what a policy of `params` goes on from.
    fn keep(&mut self, solution: &Solution, params: &PerseusParams, stages: usize) {
        let one_round = PerseusParams {
            rounds: 1,
            stages,
            ..params.clone()
        };
        (self.write)(solution, &one_round, None);
        self.last = Instant::now();
    }

    /// Writes `solution` of `params`, stopped in a later round as `later` says.
    fn keep_later(&mut self, solution: &Solution, params: &PerseusParams, later: &LaterRef<'_>) {
        (self.write)(solution, params, Some(later));
        self.last = Instant::now();
    }
}

impl Solution {
    /// The rounds of `params` on `solution`: all of them from an unsolved one; from a
    /// solution of one round (read from a file) the rest of its stages and the later
    /// rounds; from one stopped in a later round (`later`), the rest of that round and the
    /// rounds after it. The same to the bit each way, since the first round's points are
    /// drawn again from the same streams and a later round's are kept, the stages go on
    /// from where the sets and progress stand, and a round needs of the rounds before it
    /// only their sets and points. The progress goes to `checkpoints` where given (module
    /// docs); pausing a round for it changes no bit, since going on from a pause is going
    /// on from its file.
    pub(super) fn solve_on(
        mut solution: Self,
        params: &PerseusParams,
        state: &SearchState<'_>,
        mut later: Option<LaterOwned>,
        mut checkpoints: Option<&mut Checkpoints<'_>>,
    ) -> Result<Self, String> {
        // The round to go on in (the first, unless stopped in a later one), its stages
        // already run, and whether they converged (then no more of them run, as a solve of
        // them all would have stopped there).
        let (resumed, done) = later
            .as_ref()
            .map_or((0, solution.stages), |l| (l.round, l.stage));
        let done_converged = done > 0 && solution.converged();
        let mut beliefs = Vec::new();
        let mut firsts = Vec::new();
        // The first round's points and searches, after which the later rounds' follow.
        let (mut first_points, mut first_searches) = (0, 0);
        let mut log = SolveLog::new(params.rounds, params.stages);
        for round in 0..params.rounds {
            if round == 0 || round > resumed {
                let guide = if round == 0 {
                    Guide::Infotaxis(SpaceAwareInfotaxis::default())
                } else {
                    Guide::Solution(&solution, params.tie_tolerance, params.decision)
                };
                collect_beliefs(params, state, round, &guide, &mut beliefs, &mut firsts)
                    .map_err(|e| e.to_string())?;
            } else if let Some(Later {
                points, firsts: f, ..
            }) = later.take()
            {
                // The kept points of every later round up to the one gone on in.
                let (from, to) = (beliefs.len(), beliefs.len() + points.len());
                if f.first().is_some_and(|&i| i != from) || f.iter().any(|&i| i >= to) {
                    return Err(format!(
                        "perseus: the solve stopped in round {} holds first points outside its {} later points",
                        resumed + 1,
                        points.len()
                    ));
                }
                beliefs.extend(points);
                firsts.extend(f);
            }
            if round == 0 {
                (first_points, first_searches) = (beliefs.len(), firsts.len());
            }
            if round < resumed {
                continue;
            }
            let mut from = if round == resumed { done } else { 0 };
            let resuming = round == resumed && (resumed > 0 || done > 0);
            if resuming && points_hash(&beliefs) != solution.points_hash {
                return Err(format!(
                    "perseus: the solve of {done} stages to go on from was solved on other belief points than these searches draw (another version's?); remove its file to solve again"
                ));
            }
            if let (true, Some(sets)) = (resuming, solution.offset.as_ref()) {
                sets.check_progress(&beliefs).map_err(|e| {
                    format!("perseus: the solve of {done} stages to go on from: {e}")
                })?;
            }
            let mut keeping = checkpoints.as_deref_mut();
            loop {
                let due = || keeping.as_ref().is_some_and(|c| c.due());
                let before = solution.stages;
                let at = Stages { round, from };
                if let Some(sets) = solution.offset.as_mut() {
                    let stage_values = &mut solution.stage_values;
                    solution.stages += sets.solve_round(
                        params,
                        at,
                        state.motion,
                        &beliefs,
                        &firsts,
                        |stage, alphas, value| {
                            stage_values.push(value);
                            log.stage(round, stage, alphas, value);
                            due()
                        },
                    );
                } else if !(resuming && from == done && done_converged) {
                    solution.solve_round(params, at, state.motion, &beliefs, &firsts, |s, a, v| {
                        log.stage(round, s, a, v);
                        due()
                    });
                }
                from += solution.stages - before;
                let Some(keep) = keeping.as_deref_mut() else {
                    break;
                };
                if from >= params.stages || solution.converged() {
                    // The first round's end: kept when later rounds follow and it ran here.
                    if round == 0 && params.rounds > 1 && from > done {
                        solution.settle(&beliefs, &firsts);
                        keep.keep(&solution, params, params.stages);
                    }
                    break;
                }
                solution.settle(&beliefs, &firsts);
                if round == 0 {
                    keep.keep(&solution, params, from);
                } else {
                    let at = Later {
                        round,
                        stage: from,
                        points: &beliefs[first_points..],
                        firsts: firsts[first_searches..].to_vec(),
                    };
                    keep.keep_later(&solution, params, &at);
                }
            }
        }
        solution.settle(&beliefs, &firsts);
        log.done(
            solution.stages,
            solution.alpha_count(),
            solution.belief_points,
            solution.start_value,
        );
        if let Some(plans) = solution.offset.as_ref().and_then(|sets| sets.plans()) {
            log.continued(plans.node_count(), solution.alpha_count());
        }
        Ok(solution)
    }

    /// The figures of the sets so far on `beliefs`: their count and hash, and the mean
    /// value of the searches' first points.
    fn settle(&mut self, beliefs: &[(usize, Vec<f64>)], firsts: &[usize]) {
        self.belief_points = beliefs.len();
        self.points_hash = points_hash(beliefs);
        let values: Vec<f64> = firsts
            .iter()
            .map(|&i| self.value_at(beliefs[i].0, &beliefs[i].1))
            .collect();
        self.start_value = values.iter().sum::<f64>() / values.len().max(1) as f64;
    }
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;
    use std::sync::Arc;

    use seek_bayes::{ObservationModel, Posterior};
    use seek_core::{Cell, Connectivity, Grid, Motion, VisitCounts};
    use seek_field::{PlumeParams, TruncatedSensor};

    use super::*;
    use crate::{FirstMeasurement, PerseusBackup, PerseusDecision, PerseusFrame};

    const MOTION: Motion = Motion::new(Connectivity::Four, false);

    fn model() -> ObservationModel {
        ObservationModel::new(
            Grid::new(5, 5).unwrap(),
            Arc::new(PlumeParams::isotropic(1.0, 1.0, 1.0).validate().unwrap()),
            Arc::new(TruncatedSensor::new(1.0, 3).unwrap()),
        )
        .unwrap()
    }

    fn cell_frame(rounds: usize) -> PerseusParams {
        PerseusParams {
            episodes: 20,
            rounds,
            stages: 12,
            exploration: 0.3,
            first_measurement: FirstMeasurement::Positive,
            ..PerseusParams::default()
        }
    }

    fn offset_frame(rounds: usize) -> PerseusParams {
        PerseusParams {
            frame: PerseusFrame::Offset,
            backup: PerseusBackup::Cell,
            decision: PerseusDecision::Plan,
            ..cell_frame(rounds)
        }
    }

    fn offset_continuations(rounds: usize) -> PerseusParams {
        PerseusParams {
            continuations: true,
            ..offset_frame(rounds)
        }
    }

    fn folder(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("seek-perseus-rounds-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// The file `solution` of `params` writes, as bytes.
    fn bytes(solution: &Solution, params: &PerseusParams, dir: &Path) -> Vec<u8> {
        let path = dir.join("written.json");
        file::write(solution, &path, params).unwrap();
        std::fs::read(&path).unwrap()
    }

    /// Solves `params` with a checkpoint after every stage, each kept in a file of its own;
    /// checks that the solve is the uninterrupted one's to the bit, and that going on from
    /// each checkpoint's file is too. Returns the round and stages each file stands at.
    fn every_checkpoint_goes_on_to_the_one_solve(
        params: &PerseusParams,
        name: &str,
    ) -> Vec<(usize, usize)> {
        let m = model();
        let start = Cell::new(2, 2);
        let mut pi = Posterior::uniform_except(m.grid(), &[start]).unwrap();
        pi.update(&m, start, 1).unwrap();
        let visits = VisitCounts::new(m.grid());
        let state = SearchState::new(&m, MOTION, &pi, start, &visits).unwrap();
        let dir = folder(name);
        let unsolved = Solution::unsolved(params, &state).unwrap();
        let one = Solution::solve_on(unsolved, params, &state, None, None).unwrap();
        let one = bytes(&one, params, &dir);

        let mut kept = Vec::new();
        let mut checkpoints = Checkpoints::every(
            Duration::ZERO,
            Box::new(|solution, file_params, later| {
                let path = dir.join(format!("{}.json", kept.len()));
                file::write_later(solution, &path, file_params, later).unwrap();
                let at = later.map_or((0, file_params.stages), |l| (l.round, l.stage));
                kept.push((path, file_params.rounds, at));
            }),
        );
        let unsolved = Solution::unsolved(params, &state).unwrap();
        let paused = Solution::solve_on(unsolved, params, &state, None, Some(&mut checkpoints));
        drop(checkpoints);
        assert!(
            bytes(&paused.unwrap(), params, &dir) == one,
            "pausing for checkpoints changed the solve"
        );
        assert!(kept.len() >= 2, "{} checkpoints", kept.len());
        for (path, rounds, (round, stages)) in &kept {
            assert_eq!(*rounds, if *round == 0 { 1 } else { params.rounds });
            let (solution, later) = match file::read(path, params, &state).unwrap() {
                file::Kept::Fewer(solution) => (solution, None),
                file::Kept::Later(solution, later) => (solution, Some(later)),
                file::Kept::Whole(_) => panic!(
                    "the checkpoint of round {round}, {stages} stages, was read as a whole solve"
                ),
            };
            if *round > 0 {
                // A solve stopped in a later round goes on only as the policy it was.
                let more = PerseusParams {
                    stages: params.stages + 1,
                    ..params.clone()
                };
                let Err(e) = file::read(path, &more, &state) else {
                    panic!("a checkpoint of round {round} was read for more stages");
                };
                assert!(
                    e.ends_with(&format!("was solved with stages = {}, this policy has stages = {}; a solve stopped in a later round goes on only as the policy it was stopped in (remove the file to solve again, or name another)", params.stages, more.stages)),
                    "{e}"
                );
            }
            let resumed = Solution::solve_on(solution, params, &state, later, None).unwrap();
            assert!(
                bytes(&resumed, params, &dir) == one,
                "going on from the checkpoint of round {round}, {stages} stages, is not the one solve"
            );
        }
        let _ = std::fs::remove_dir_all(&dir);
        kept.into_iter().map(|(_, _, at)| at).collect()
    }

    #[test]
    fn a_solve_paused_at_every_stage_goes_on_from_each_file_to_its_bits() {
        for (frame, params) in [
            ("cell", cell_frame as fn(usize) -> PerseusParams),
            ("offset", offset_frame),
            ("offset-continuations", offset_continuations),
        ] {
            // One round: a file after every stage but the last (the solve's own file
            // follows it), each of the stages run so far.
            let one_round = params(1);
            let at = every_checkpoint_goes_on_to_the_one_solve(&one_round, &format!("{frame}-1"));
            let ran = at.len() + 1;
            let first: Vec<_> = (1..ran).map(|k| (0, k)).collect();
            assert_eq!(at, first, "{frame}");
            // Two rounds: the same, then at the first round's end a file of one round of
            // the policy's stages, then one after every stage of the second round but its
            // last, which are the policy's, stopped in round 2.
            let two_rounds = params(2);
            let at = every_checkpoint_goes_on_to_the_one_solve(&two_rounds, &format!("{frame}-2"));
            assert_eq!(
                at[..ran],
                [&first[..], &[(0, two_rounds.stages)]].concat()[..],
                "{frame}"
            );
            let second: Vec<_> = (1..at.len() - ran + 1).map(|k| (1, k)).collect();
            assert_eq!(at[ran..], second[..], "{frame}");
            assert!(
                !second.is_empty(),
                "{frame}: no checkpoint in the second round"
            );
        }
    }
}
