//! Decisions of the Table I scenario with wind, rebuilt from an episode's measurements and
//! moves (replayed with the simulator's updates: eq. 9 after each measurement, the absence
//! of the source at each visited cell), so they do not depend on the planner that chose
//! the moves. Shared by the tests and the planner's benches.

#![allow(dead_code, unreachable_pub)]

use std::sync::Arc;

use seek_bayes::{ObservationModel, Posterior};
use seek_core::{Cell, Connectivity, Grid, Motion, VisitCounts};
use seek_field::{PlumeParams, PoissonSensor};
use seek_policy::SearchState;

/// The start of both episodes (the scenario's fixed start).
pub const START: (usize, usize) = (85, 95);

/// Episode 12 of BLMPC under master seed 2021 up to the decision at (49, 6) that once ran
/// for over 15 minutes: entropy 1.57 bits, so a horizon of 31 steps, the posterior spread
/// over a few nearby cells (0.787 at (50, 10), 0.064 at (46, 10), 0.037 at (51, 7), ...),
/// whose best plans tour among them revisiting each with decaying rewards.
///
/// A number is a measurement (counts in 5 s) at the robot's cell; letters are moves (`L`,
/// `R`: x - 1, x + 1; `U`, `D`: y - 1, y + 1; `.`: stay).
pub const HARD: &str = "0 LLL 1 LLLL 0 LLLL 0 LLLL 0 LLLL 0 LLLL 0 LLLL 2 LLLL 1 LLUU 0 UUUU \
    1 UUUU 1 UUUU 2 UUUU 0 UUUL 1 UUUU 1 LUUU 4 UUUUU 3 LUUUU 2 UUUUU 3 UUUUU 4 UUUUU 0 LLDDD \
    0 RRRRR 2 DLDUD 1 RRUUU 1 LLLUU 3 UUUUU 3 UUUUU 3 UUUUU 2 LLUUU 6 LULUUR 2 DRRUUU 5 \
    RUUU.L 3 LLU.UR 5 ULUUURD 8 RUUULLDR. 8 UUR.ULUDLDR 2 RR.UUDDD.. 3 LLLLUUUDD 1 RUUURRRLD 0";

/// The optimal objective of [`HARD`] (proven by the exact solver).
pub const HARD_OPTIMUM: f64 = 2.458_193_616_317_027;

/// Episode 19, up to the decision at (50, 13): entropy 3.10 bits, a horizon of 16 steps,
/// the mass spread wider (the slowest decision of the episode before the transposition
/// table, 431 507 nodes).
pub const SPREAD: &str = "0 LLL 0 LLL 0 LLL 0 LLL 1 LLLL 0 LLLL 0 LLLL 0 LLLL 1 LLLL 2 LLLL 0 \
    UUUU 1 UUUL 0 UUUU 4 UUUU 0 UUUU 2 UUUU 1 UUUU 0 LLUU 0 RRRR 3 RRRU 2 RUUU 1 UUULL 2 UUUUU \
    1 LLUUU 2 UUUUU 2 UUUUL 2 UUUUU 3 UUUUU 6 LULUUR 1 DRRRU 3 UUUUUL 1 RRRDLD 2 LLLULU 3 \
    LUUUUU 3 UUUUUR 5 ULLUURR 1 RRRDL.D 14";

/// The optimal objective of [`SPREAD`] (proven by the exact solver).
pub const SPREAD_OPTIMUM: f64 = 2.005_583_719_660_925;

/// What the robot knows at a decision.
pub struct Decision {
    pub model: ObservationModel,
    pub posterior: Posterior,
    pub visits: VisitCounts,
    pub robot: Cell,
}

impl Decision {
    /// The decision at the end of `walk` (see [`HARD`] for the notation).
    pub fn replay(walk: &str) -> Self {
        let grid = Grid::new(101, 101).unwrap();
        let plume = PlumeParams::default()
            .with_wind([0.0, 1.0])
            .validate()
            .unwrap();
        let model = ObservationModel::new(
            grid,
            Arc::new(plume),
            Arc::new(PoissonSensor::new(5.0).unwrap()),
        )
        .unwrap();
        let mut robot = Cell::new(START.0, START.1);
        let mut posterior = Posterior::uniform_except(grid, &[robot]).unwrap();
        let mut visits = VisitCounts::new(grid);
        visits.visit(robot);
        for token in walk.split_whitespace() {
            if let Ok(z) = token.parse::<u32>() {
                posterior.update(&model, robot, z).unwrap();
                continue;
            }
            for step in token.chars() {
                robot = match step {
                    'L' => Cell::new(robot.x - 1, robot.y),
                    'R' => Cell::new(robot.x + 1, robot.y),
                    'U' => Cell::new(robot.x, robot.y - 1),
                    'D' => Cell::new(robot.x, robot.y + 1),
                    '.' => robot,
                    other => panic!("not a move: {other}"),
                };
                visits.visit(robot);
                posterior.observe_absence(robot, 1.0).unwrap();
            }
        }
        Self {
            model,
            posterior,
            visits,
            robot,
        }
    }

    /// The scenario's motion: 4-connectivity with staying.
    pub fn motion(&self) -> Motion {
        Motion::new(Connectivity::Four, true)
    }

    /// The search state of the decision, without a budget.
    pub fn state(&self) -> SearchState<'_> {
        SearchState::new(
            &self.model,
            self.motion(),
            &self.posterior,
            self.robot,
            &self.visits,
        )
        .expect("a decision of one grid")
    }
}
