//! Tests of the puff world.

use rand::SeedableRng;

use super::*;

fn run(params: PuffParams, seed: u64) -> PuffRun {
    params
        .validate()
        .unwrap()
        .run(Cell::new(50, 50), ChaCha8Rng::seed_from_u64(seed))
}

#[test]
fn bad_keys_are_named() {
    let bad = |p: PuffParams| p.validate().unwrap_err().key;
    assert_eq!(
        bad(PuffParams {
            puff_rate: 0.0,
            ..PuffParams::default()
        }),
        "puff_rate"
    );
    assert_eq!(
        bad(PuffParams {
            meander: f64::NAN,
            ..PuffParams::default()
        }),
        "meander"
    );
    assert_eq!(
        bad(PuffParams {
            substep: -1.0,
            ..PuffParams::default()
        }),
        "substep"
    );
    assert_eq!(
        bad(PuffParams {
            wind: [0.0, f64::INFINITY],
            ..PuffParams::default()
        }),
        "wind"
    );
    assert_eq!(
        bad(PuffParams {
            spin_up: Some(-5.0),
            ..PuffParams::default()
        }),
        "spin_up"
    );
    assert_eq!(
        bad(PuffParams {
            puff_rate: 1e6,
            ..PuffParams::default()
        }),
        "puff_rate"
    );
}

/// The live puffs after spin-up are a Poisson number with mean `rate * lifetime`; a
/// world stepped with no spin-up holds none.
#[test]
fn a_developed_plume_holds_rate_times_lifetime_puffs() {
    let p = PuffParams {
        puff_rate: 2.0,
        puff_lifetime: 100.0,
        ..PuffParams::default()
    };
    let n: Vec<usize> = (0..200).map(|s| run(p.clone(), s).puffs().len()).collect();
    let mean = n.iter().sum::<usize>() as f64 / n.len() as f64;
    // Poisson(200): the mean of 200 draws has standard deviation 1.
    assert!((mean - 200.0).abs() < 5.0, "{mean}");
    let cold = run(
        PuffParams {
            spin_up: Some(0.0),
            ..p
        },
        1,
    );
    assert!(cold.puffs().is_empty());
}

/// Stepping the world from cold for its whole spin-up gives the same spread as the exact
/// draw: the mean squared distance from the source of a puff of age `t` is `4 D t`.
#[test]
fn the_exact_spin_up_matches_stepping() {
    let p = PuffParams {
        puff_rate: 1.0,
        puff_lifetime: 50.0,
        puff_diffusivity: 2.0,
        ..PuffParams::default()
    };
    let msd = |r: &PuffRun| {
        let puffs = r.puffs();
        let aged: Vec<f64> = puffs
            .iter()
            .filter(|q| q.born < r.step)
            .map(|q| {
                let age = (r.step - q.born) as f64;
                ((q.x - 50.0).powi(2) + (q.y - 50.0).powi(2)) / (4.0 * 2.0 * age)
            })
            .collect();
        aged.iter().sum::<f64>() / aged.len().max(1) as f64
    };
    let (mut exact, mut stepped) = (0.0, 0.0);
    let reps = 300;
    for s in 0..reps {
        exact += msd(&run(p.clone(), s));
        let mut cold = run(
            PuffParams {
                spin_up: Some(0.0),
                ..p.clone()
            },
            s + 10_000,
        );
        cold.advance_to(50.0);
        stepped += msd(&cold);
    }
    let (exact, stepped) = (exact / reps as f64, stepped / reps as f64);
    assert!((exact - 1.0).abs() < 0.05, "exact spin-up: {exact}");
    assert!((stepped - 1.0).abs() < 0.05, "stepped: {stepped}");
}

/// With a steady wind and no random walk the puffs ride the wind in a line: a cell
/// downwind is hit by every puff passing, one upwind never.
#[test]
fn a_steady_wind_carries_the_puffs_downwind() {
    let mut r = run(
        PuffParams {
            wind: [1.0, 0.0],
            puff_diffusivity: 0.0,
            puff_radius: 0.5,
            puff_lifetime: 40.0,
            ..PuffParams::default()
        },
        3,
    );
    assert!(
        r.puffs()
            .iter()
            .all(|p| (p.y - 50.0).abs() < 1e-12 && p.x >= 50.0)
    );
    let down = r.hits(Cell::new(60, 50), 0.0, 100.0);
    let up = r.hits(Cell::new(40, 50), 100.0, 100.0);
    assert!(down > 50, "{down}");
    assert_eq!(up, 0);
}

/// The same seed gives the same puffs whatever the robot does: measuring or not in
/// between does not change the world at a later time.
#[test]
fn the_world_does_not_depend_on_the_robot() {
    let p = PuffParams {
        wind: [0.5, 0.2],
        meander: 0.4,
        puff_lifetime: 60.0,
        ..PuffParams::default()
    };
    let mut a = run(p.clone(), 9);
    let mut b = run(p, 9);
    a.hits(Cell::new(52, 50), 0.0, 5.0);
    a.hits(Cell::new(53, 51), 7.0, 5.0);
    a.advance_to(30.0);
    b.advance_to(30.0);
    let place = |r: &PuffRun| -> Vec<(f64, f64, i64)> {
        r.puffs().iter().map(|p| (p.x, p.y, p.born)).collect()
    };
    assert_eq!(place(&a), place(&b));
    assert_eq!(a.angle(), b.angle());
}

/// A frame counts each puff once per cell however many substeps it covers it; with a
/// frame per substep, "some frame exceeds 0.5" is "some puff covered the cell".
#[test]
fn frames_agree_with_hits() {
    let p = PuffParams {
        wind: [0.3, 0.0],
        meander: 0.5,
        puff_lifetime: 80.0,
        puff_radius: 1.5,
        ..PuffParams::default()
    };
    let grid = Grid::new(101, 101).unwrap();
    let cell = Cell::new(54, 50);
    let mut a = run(p.clone(), 4);
    let mut b = run(p, 4);
    let mut agree = 0;
    for w in 0..40 {
        let from = f64::from(w) * 5.0;
        let hits = a.hits(cell, from, 5.0);
        let detected = (0..5).any(|k| {
            let f = b.concentration(grid, from + f64::from(k), 1.0);
            f[grid.index(cell)] > 0.5
        });
        assert_eq!(hits > 0, detected, "window {w}");
        agree += usize::from(hits > 0);
    }
    assert!(agree > 3, "the cell must see some puffs: {agree}");
}
