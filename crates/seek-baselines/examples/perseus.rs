//! Solves an isotropic search with Perseus and prints what the solve found: belief points,
//! stages, alpha vectors, and the value it promises from the start after each stage.
//!
//! The grid is `SIDE x SIDE` (default 19, the isotropic-19 case: lambda = 1, R dt = 1,
//! three hit categories), the robot at the centre after a first hit; the argument is the
//! policy's parameters as `key = value` pairs separated by ", " (`first_measurement` is
//! `"positive"`).
//!
//! ```sh
//! cargo run --release -p seek-baselines --example perseus -- 'episodes = 1000, stages = 150'
//! SIDE=9 cargo run --release -p seek-baselines --example perseus -- 'rounds = 1'
//! ```

use std::sync::Arc;
use std::time::Instant;

use seek_baselines::PerseusParams;
use seek_bayes::{ObservationModel, Posterior};
use seek_core::{Grid, Motion, VisitCounts};
use seek_field::{PlumeParams, TruncatedSensor};
use seek_policy::SearchState;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let table = format!(
        "{}\nfirst_measurement = \"positive\"",
        args.first().map_or("", |s| s.as_str()).replace(", ", "\n")
    );
    let params: PerseusParams = toml::from_str(&table)?;
    let side: usize = std::env::var("SIDE").map_or(Ok(19), |s| s.parse())?;
    let grid = Grid::new(side, side)?;
    let model = ObservationModel::new(
        grid,
        Arc::new(PlumeParams::isotropic(1.0, 1.0, 1.0).validate()?),
        Arc::new(TruncatedSensor::new(1.0, 3)?),
    )?;
    let mut pi = Posterior::uniform_except(grid, &[grid.center()])?;
    pi.update(&model, grid.center(), 1)?;
    let visits = VisitCounts::new(grid);
    let motion = Motion::new(seek_core::Connectivity::Four, false);
    let state = SearchState::new(&model, motion, &pi, grid.center(), &visits)?;
    let policy = params.validate()?;
    let t = Instant::now();
    let s = policy.solution(&state)?;
    println!(
        "solved in {:.1} s: {} belief points, {} stages, {} alpha vectors, start value {:.3}",
        t.elapsed().as_secs_f64(),
        s.belief_points,
        s.stages,
        s.alpha_count(),
        s.start_value
    );
    for (i, v) in s.stage_values.iter().enumerate() {
        if i < 10 || i % 10 == 9 {
            println!("stage {:4}: {v:.3}", i + 1);
        }
    }
    Ok(())
}
