//! Unit tests of the source-term model and belief.

use super::*;
use std::sync::Arc;

use seek_core::{Cell, Grid, math};
use seek_field::{Field, PlumeParams, PoissonSensor, Sensor};

fn plume(release_rate: f64, wind_angle: f64) -> Arc<dyn Field> {
    Arc::new(
        PlumeParams {
            release_rate,
            wind: [0.0, 1.0],
            wind_angle,
            ..PlumeParams::default()
        }
        .validate()
        .unwrap(),
    )
}

fn model(grid: Grid, linear: bool) -> SourceTermModel {
    let rates = Axis {
        values: vec![0.5, 1.0, 2.0],
        log_spaced: true,
    };
    let angles = Axis {
        values: vec![-0.3, 0.0, 0.3],
        log_spaced: false,
    };
    let mut fields = Vec::new();
    for &a in &angles.values {
        for &q in &rates.values {
            fields.push(plume(q, a));
        }
    }
    SourceTermModel::new(
        grid,
        Arc::new(PoissonSensor::new(5.0).unwrap()),
        rates,
        angles,
        fields,
        linear,
    )
    .unwrap()
}

#[test]
fn scaled_kernels_are_the_fields_rates() {
    let grid = Grid::new(21, 21).unwrap();
    let m = model(grid, true);
    for l in 0..m.level_count() {
        let level = m.level(l);
        let (q, a) = m.level_values(l);
        let direct = plume(q, a);
        for (dx, dy) in [(0, 0), (3, -4), (-20, 20), (7, 1)] {
            let want = direct.rate_at_offset(dx, dy).unwrap();
            let got = level.kernel().unwrap().get(dx, dy);
            assert!((got - want).abs() <= 1e-13 * want, "level {l} ({dx},{dy})");
        }
    }
}

#[test]
fn the_joint_update_is_bayes_rule_on_the_product() {
    // Against eq. (9) written out cell by cell and level by level.
    let grid = Grid::new(9, 7).unwrap();
    let m = model(grid, true);
    let mut joint = JointPosterior::uniform_except(&m, &[Cell::new(4, 3)]).unwrap();
    let mut brute: Vec<Vec<f64>> = (0..m.level_count())
        .map(|l| grid.cells().map(|c| joint.prob(c, l)).collect::<Vec<f64>>())
        .collect();
    for (at, z) in [
        (Cell::new(4, 3), 0),
        (Cell::new(4, 4), 3),
        (Cell::new(2, 4), 1),
    ] {
        joint.update(&m, at, z).unwrap();
        let mut total = 0.0;
        for (l, row) in brute.iter_mut().enumerate() {
            let level = m.level(l);
            for (i, p) in row.iter_mut().enumerate() {
                let rate = level.field().rate(grid.cell(i), at);
                *p *= level.sensor().likelihood(z, rate);
                total += *p;
            }
        }
        for row in &mut brute {
            for p in row.iter_mut() {
                *p /= total;
            }
        }
    }
    for (l, row) in brute.iter().enumerate() {
        for (i, &want) in row.iter().enumerate() {
            let got = joint.prob(grid.cell(i), l);
            assert!(
                (got - want).abs() <= 1e-12 * want.max(1e-300),
                "l {l} i {i}"
            );
        }
    }
    let marginal: f64 = grid.cells().map(|c| joint.marginal().prob(c)).sum();
    assert!((marginal - 1.0).abs() < 1e-12);
    let c = Cell::new(2, 2);
    let want: f64 = (0..m.level_count()).map(|l| joint.prob(c, l)).sum();
    assert!((joint.marginal().prob(c) - want).abs() <= 1e-12 * want);
}

#[test]
fn the_expected_rate_map_is_the_full_expectation() {
    let grid = Grid::new(21, 17).unwrap();
    for linear in [true, false] {
        let m = model(grid, linear);
        assert_eq!(m.shares_release_kernels(), linear);
        let mut joint = JointPosterior::uniform_except(&m, &[Cell::new(3, 3)]).unwrap();
        joint.update(&m, Cell::new(3, 3), 2).unwrap();
        joint.update(&m, Cell::new(10, 8), 0).unwrap();
        let map = joint.expected_rate_map(&m).unwrap();
        let top = map.argmax().1;
        for at in [
            Cell::new(0, 0),
            Cell::new(3, 3),
            Cell::new(20, 16),
            Cell::new(11, 2),
        ] {
            let mut want = 0.0;
            for l in 0..m.level_count() {
                for theta in grid.cells() {
                    want += joint.prob(theta, l) * m.level(l).field().rate(theta, at);
                }
            }
            assert!((map.get(at) - want).abs() <= 1e-9 * top, "{linear} {at}");
            let direct = joint.expected_rate(&m, at).unwrap();
            assert!((direct - want).abs() <= 1e-12 * top);
        }
    }
}

#[test]
fn absence_zeroes_the_cell_on_every_level_and_moves_the_weights() {
    let grid = Grid::new(9, 9).unwrap();
    let m = model(grid, true);
    let mut joint = JointPosterior::uniform_except(&m, &[]).unwrap();
    joint.update(&m, Cell::new(4, 4), 4).unwrap();
    let before: Vec<f64> = joint.weights().to_vec();
    let cell = Cell::new(4, 4);
    let p: Vec<f64> = (0..m.level_count())
        .map(|l| joint.conditional_prob(cell, l))
        .collect();
    joint.observe_absence(cell, 1.0).unwrap();
    assert_eq!(joint.marginal().prob(cell), 0.0);
    let norm: f64 = before.iter().zip(&p).map(|(w, p)| w * (1.0 - p)).sum();
    for l in 0..m.level_count() {
        let want = before[l] * (1.0 - p[l]) / norm;
        assert!((joint.weights()[l] - want).abs() <= 1e-12, "level {l}");
        assert_eq!(joint.conditional_prob(cell, l), 0.0);
    }
    assert!(joint.observe_absence(cell, 1.5).is_err());
}

#[test]
fn bad_models_and_measurements_are_refused_unchanged() {
    let grid = Grid::new(9, 9).unwrap();
    let sensor: Arc<dyn Sensor> = Arc::new(PoissonSensor::new(5.0).unwrap());
    let axis = |v: Vec<f64>| Axis {
        values: v,
        log_spaced: false,
    };
    let e = SourceTermModel::new(
        grid,
        Arc::clone(&sensor),
        axis(vec![2.0, 1.0]),
        Axis::known(0.0),
        vec![plume(2.0, 0.0), plume(1.0, 0.0)],
        true,
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("release_rate levels must increase"),
        "{e}"
    );
    let e = SourceTermModel::new(
        grid,
        Arc::clone(&sensor),
        Axis::known(1.0),
        Axis::known(0.0),
        vec![plume(1.0, 0.0)],
        true,
    )
    .unwrap_err();
    assert!(e.to_string().contains("no parameter is unknown"), "{e}");
    let e = SourceTermModel::new(
        grid,
        sensor,
        axis(vec![0.0, 1.0]),
        Axis::known(0.0),
        vec![plume(1.0, 0.0)],
        true,
    )
    .unwrap_err();
    assert!(e.to_string().contains("1 fields for 2 x 1 levels"), "{e}");
    let m = model(grid, true);
    let mut joint = JointPosterior::uniform_except(&m, &[]).unwrap();
    let before = joint.clone();
    assert!(joint.update(&m, Cell::new(9, 0), 1).is_err());
    assert!(joint.update_tempered(&m, Cell::new(1, 0), 1, 0.0).is_err());
    let other = model(Grid::new(5, 5).unwrap(), true);
    assert!(joint.update(&other, Cell::new(1, 0), 1).is_err());
    assert_eq!(joint, before);
}

#[test]
fn the_planning_level_follows_the_posterior_mean() {
    let grid = Grid::new(9, 9).unwrap();
    let m = model(grid, true);
    let joint = JointPosterior::uniform_except(&m, &[]).unwrap();
    // Uniform: the middle of both axes (ln 1 is the mean of ln 0.5 and ln 2).
    assert_eq!(m.level_values(joint.planning_level(&m)), (1.0, 0.0));
    assert!((joint.release_rate_mean(&m) - 3.5 / 3.0).abs() < 1e-15);
    assert!(joint.wind_angle_mean(&m).abs() < 1e-15);
    assert!((joint.level_entropy() - math::ln(9.0)).abs() < 1e-12);
}
