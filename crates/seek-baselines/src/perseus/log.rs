//! What a long solve says while it runs. A solve of isotropic-19 runs for an hour or more
//! on its first decision, inside a run that prints nothing until its episodes end; a line
//! on the standard error at most once a [`SolveLog::EVERY`] says where it stands, and one
//! more when it ends. A solve shorter than that says nothing, so tests, quick runs and
//! Python sessions see no line from it. Nothing here touches the solve's numbers.

use std::time::{Duration, Instant};

/// The solve's clock and the lines it has said (or, in tests, kept).
#[derive(Debug)]
pub(crate) struct SolveLog {
    every: Duration,
    started: Instant,
    last: Instant,
    rounds: usize,
    stages: usize,
    /// The lines kept instead of printed, when `Some` (tests).
    kept: Option<Vec<String>>,
}

impl SolveLog {
    /// The least time between two lines, and the least a solve runs before it says it ended.
    pub(crate) const EVERY: Duration = Duration::from_secs(60);

    /// The log of a solve of `rounds` rounds of at most `stages` stages, started now.
    pub(crate) fn new(rounds: usize, stages: usize) -> Self {
        Self::every(Self::EVERY, rounds, stages, false)
    }

    /// A log whose lines are `every` apart, kept rather than printed when `keep`.
    fn every(every: Duration, rounds: usize, stages: usize, keep: bool) -> Self {
        let now = Instant::now();
        Self {
            every,
            started: now,
            last: now,
            rounds,
            stages,
            kept: keep.then(Vec::new),
        }
    }

    /// A stage has ended: `stage` (counted from 0) of round `round` (from 0), the set then
    /// `alphas` alpha vectors, the searches' first points valued `start_value` on average.
    pub(crate) fn stage(&mut self, round: usize, stage: usize, alphas: usize, start_value: f64) {
        if self.last.elapsed() < self.every {
            return;
        }
        self.last = Instant::now();
        let line = format!(
            "perseus: round {} of {}, stage {} of at most {}, {} in: {alphas} alpha vectors, start value {start_value:.4} steps",
            round + 1,
            self.rounds,
            stage + 1,
            self.stages,
            elapsed(self.started.elapsed()),
        );
        self.say(line);
    }

    /// The solve has ended with `stages` stages in all, `alphas` alpha vectors on `points`
    /// belief points, valued `start_value` at the start.
    pub(crate) fn done(&mut self, stages: usize, alphas: usize, points: usize, start_value: f64) {
        let took = self.started.elapsed();
        if took < self.every {
            return;
        }
        let rounds = match self.rounds {
            1 => "in one round".to_string(),
            r => format!("over {r} rounds"),
        };
        let line = format!(
            "perseus: solved in {}: {stages} stages {rounds}, {alphas} alpha vectors on {points} belief points, start value {start_value:.4} steps",
            elapsed(took),
        );
        self.say(line);
    }

    /// With `continuations = true`: the `plans` a decision searches, the set's `alphas`
    /// with every plan they continue with (said after [`SolveLog::done`], when it says).
    pub(crate) fn continued(&mut self, plans: usize, alphas: usize) {
        if self.started.elapsed() < self.every {
            return;
        }
        let line = format!(
            "perseus: with their continuations, {plans} plans for the decisions ({:.1} times the {alphas} alpha vectors)",
            plans as f64 / alphas.max(1) as f64
        );
        self.say(line);
    }

    fn say(&mut self, line: String) {
        match &mut self.kept {
            Some(lines) => lines.push(line),
            None => eprintln!("{line}"),
        }
    }
}

/// `d` in seconds under two minutes, else in whole minutes.
fn elapsed(d: Duration) -> String {
    let s = d.as_secs();
    if s < 120 {
        format!("{s} s")
    } else {
        format!("{} min", s / 60)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_log_of_no_wait_says_every_stage_and_the_end_by_round_and_stage_counted_from_one() {
        let mut log = SolveLog::every(Duration::ZERO, 2, 300, true);
        log.stage(0, 0, 131, 13.5);
        log.stage(1, 36, 9484, 11.77183);
        log.done(300, 9484, 24705, 11.77183);
        let lines = log.kept.expect("kept");
        assert_eq!(lines.len(), 3);
        assert!(
            lines[0].starts_with("perseus: round 1 of 2, stage 1 of at most 300, 0 s in: 131 alpha vectors, start value 13.5000 steps"),
            "{}",
            lines[0]
        );
        assert!(lines[1].contains("round 2 of 2, stage 37 of at most 300"));
        assert!(lines[1].ends_with("9484 alpha vectors, start value 11.7718 steps"));
        assert!(
            lines[2].starts_with("perseus: solved in 0 s: 300 stages over 2 rounds, 9484 alpha vectors on 24705 belief points"),
            "{}",
            lines[2]
        );
    }

    #[test]
    fn a_solve_of_one_round_says_so_in_the_singular() {
        let mut log = SolveLog::every(Duration::ZERO, 1, 60, true);
        log.done(60, 4704, 12144, 12.163);
        let lines = log.kept.expect("kept");
        assert_eq!(
            lines,
            [
                "perseus: solved in 0 s: 60 stages in one round, 4704 alpha vectors on 12144 belief points, start value 12.1630 steps"
            ]
        );
    }

    #[test]
    fn a_solve_with_its_continuations_says_how_many_plans_its_decisions_search() {
        let mut log = SolveLog::every(Duration::ZERO, 1, 60, true);
        log.done(60, 4704, 12144, 12.163);
        log.continued(52481, 4704);
        let lines = log.kept.expect("kept");
        assert_eq!(
            lines[1],
            "perseus: with their continuations, 52481 plans for the decisions (11.2 times the 4704 alpha vectors)"
        );
    }

    #[test]
    fn a_solve_shorter_than_the_wait_says_nothing() {
        let mut log = SolveLog::every(Duration::from_secs(3600), 1, 60, true);
        for stage in 0..60 {
            log.stage(0, stage, 10 + stage, 12.0);
        }
        log.done(60, 70, 1000, 12.0);
        log.continued(700, 70);
        assert_eq!(log.kept, Some(Vec::new()));
    }

    #[test]
    fn elapsed_times_are_seconds_under_two_minutes_then_whole_minutes() {
        assert_eq!(elapsed(Duration::from_secs(59)), "59 s");
        assert_eq!(elapsed(Duration::from_secs(119)), "119 s");
        assert_eq!(elapsed(Duration::from_secs(120)), "2 min");
        assert_eq!(
            elapsed(Duration::from_secs(2 * 3600 + 19 * 60 + 59)),
            "139 min"
        );
    }
}
