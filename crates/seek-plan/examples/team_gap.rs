//! The gap of BLMPC's team solver (sequential, then iterated best response) to the exact
//! joint optimum of the team's problem (11), on instances small enough to enumerate.
//!
//! Each instance: a 15 x 15 grid of the paper's plume (no wind) or of a sharp exponential
//! field, a uniform prior updated with 1 to 5 measurements drawn from a random source at
//! random cells, robots at random cells near the middle (the first two sometimes in one
//! cell). Prints, per team size and horizon, how often the best response is the joint
//! optimum and its relative gap `(J* - J) / J*`.
//!
//! ```sh
//! cargo run --release -p seek-plan --example team_gap -- [instances]
//! ```

use std::sync::Arc;

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

use seek_bayes::{ObservationModel, Posterior};
use seek_core::{Cell, Connectivity, Grid, Motion, VisitCounts};
use seek_field::{ExponentialParams, Field, PlumeParams, PoissonSensor};
use seek_plan::{BlmpcParams, SolverKind};
use seek_policy::SearchState;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let instances: u64 = match std::env::args().nth(1) {
        Some(n) => n.parse().map_err(|e| format!("instances: {n:?}: {e}"))?,
        None => 200,
    };
    let blmpc = BlmpcParams::default().validate()?;
    let exact = BlmpcParams {
        solver: SolverKind::Exhaustive,
        ..BlmpcParams::default()
    }
    .validate()?;
    let grid = Grid::new(15, 15)?;
    let sensor = Arc::new(PoissonSensor::new(5.0)?);
    let fields: [Arc<dyn Field>; 2] = [
        Arc::new(PlumeParams::default().validate()?),
        Arc::new(
            ExponentialParams {
                release_rate: 1.0,
                length: 1.5,
            }
            .validate()?,
        ),
    ];
    let models: Vec<ObservationModel> = fields
        .iter()
        .map(|f| ObservationModel::new(grid, Arc::clone(f), sensor.clone()))
        .collect::<Result<_, _>>()?;
    let motion = Motion::new(Connectivity::Four, true);
    println!("| robots | horizon | instances | best response optimal | mean gap | largest gap |");
    println!("|---:|---:|---:|---:|---:|---:|");
    for (robots, horizon) in [(2, 2), (2, 3), (2, 4), (3, 2), (3, 3), (4, 2)] {
        let (mut optimal, mut sum, mut worst) = (0u64, 0.0f64, 0.0f64);
        for i in 0..instances {
            let mut rng = Pcg64::seed_from_u64(i * 7919 + robots as u64 * 31 + horizon as u64);
            let model = &models[(i % 2) as usize];
            let source = grid.cell(rng.random_range(0..grid.len()));
            let mut posterior = Posterior::uniform(grid);
            let mut visits = VisitCounts::new(grid);
            for _ in 0..rng.random_range(1..6) {
                let at = grid.cell(rng.random_range(0..grid.len()));
                let z = model.sensor().sample(model.rate(source, at), &mut rng);
                posterior.update(model, at, z)?;
                visits.visit(at);
            }
            let mut cells: Vec<Cell> = (0..robots)
                .map(|_| Cell::new(rng.random_range(4..11), rng.random_range(4..11)))
                .collect();
            if i % 3 == 0 {
                cells[1] = cells[0];
            }
            let lead = SearchState::new(model, motion, &posterior, cells[0], &visits)?;
            let states: Vec<SearchState<'_>> = cells
                .iter()
                .map(|&robot| SearchState { robot, ..lead })
                .collect();
            let team = blmpc.solve_team_with_horizon(&states, horizon)?;
            let best = exact.solve_team_exact(&states, horizon)?;
            let gap = (best.value - team.value) / best.value;
            if gap <= 1e-12 {
                optimal += 1;
            }
            sum += gap.max(0.0);
            worst = worst.max(gap);
        }
        println!(
            "| {robots} | {horizon} | {instances} | {:.1}% | {:.2e} | {:.2e} |",
            100.0 * optimal as f64 / instances as f64,
            sum / instances as f64,
            worst
        );
    }
    Ok(())
}
