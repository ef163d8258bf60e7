//! The shared lookahead against brute force: for every cell of small grids, every sensor
//! model, translation-invariant and general fields, and detection 1 and below 1, the
//! infotaxis, entrotaxis and space-aware infotaxis objectives equal the ones computed by
//! updating a cloned posterior for each outcome, to 1e-10.

#![allow(
    clippy::disallowed_methods,
    reason = "the platform's libm as an independent reference"
)]

mod common;

use std::sync::Arc;

use common::{
    SENSORS, SensorKind, brute_force, brute_force_terms, exponential, isotropic,
    measured_posterior, model, windy_plume,
};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use seek_baselines::{Entrotaxis, Infotaxis, Lookahead, SpaceAwareInfotaxis};
use seek_bayes::{OUTCOME_TAIL, ObservationModel, Posterior};
use seek_field::PlumeParams;

const TOL: f64 = 1e-10;

/// The error in `w log2(D + 2^(H_bits - 1) - 1/2)` (space-aware infotaxis' term of one
/// outcome of weight `w`) that errors of `TOL / w` in the mean distance `D` and the entropy
/// `H` (nats) make, to first order: `TOL (1 + 2^(H_bits - 1)) / (v ln 2)` with `v` the
/// argument, and `TOL` where the value is the raw argument (`v <= 0`).
fn space_aware_tolerance(d: f64, h_nats: f64) -> f64 {
    let h_bits = h_nats / std::f64::consts::LN_2;
    let v = d + (h_bits - 1.0).exp2() - 0.5;
    if v > 0.0 {
        TOL * (1.0 + (h_bits - 1.0).exp2()) / (v * std::f64::consts::LN_2)
    } else {
        TOL
    }
}

fn check_every_cell(model: &ObservationModel, pi: &Posterior, detection: f64, what: &str) {
    let look = Lookahead::new(model, pi, detection).unwrap();
    let h = pi.entropy();
    for cell in model.grid().cells() {
        let terms = brute_force_terms(model, pi, cell, detection);
        let (info, entro, _) = brute_force(model, pi, cell, detection);
        // Infotaxis scores the expected entropy less the current one.
        let got_info = Infotaxis::score(&look, cell).unwrap() + h;
        let got_entro = Entrotaxis::score(&look, cell).unwrap();
        let got_sai = SpaceAwareInfotaxis::score(&look, cell).unwrap();
        assert!(
            (got_info - info).abs() < TOL,
            "{what}: infotaxis at {cell}: {got_info} vs brute force {info}"
        );
        assert!(
            (got_entro - entro).abs() < TOL,
            "{what}: entrotaxis at {cell}: {got_entro} vs brute force {entro}"
        );
        // Space-aware infotaxis: outcome by outcome, the weight agrees to 1e-12, and the
        // entropy and mean distance times the weight to `TOL` (an outcome of tiny weight
        // has a belief known less precisely, and counts as little); the objective then
        // agrees to within what those errors allow (`space_aware_tolerance`), since
        // `log2(D + 2^(H - 1) - 1/2)` is ill-conditioned where its argument is small (a
        // belief collapsed onto the cells next to the candidate). The outcomes the
        // lookahead omits (predictive mass below `OUTCOME_TAIL`) must weigh almost nothing.
        let f = look.forecast(cell).unwrap();
        let mut allowed = TOL;
        let (mut sai_kept, mut sai_rest) = (0.0, 0.0);
        for t in &terms {
            match f.outcomes.iter().find(|o| o.z == t.z && o.weight > 0.0) {
                Some(o) => {
                    let d = o.mean_distance.unwrap();
                    assert!(
                        (o.weight - t.weight).abs() < 1e-12
                            && t.weight * (o.entropy - t.entropy).abs() < TOL
                            && t.weight * (d - t.mean_distance).abs() < TOL,
                        "{what}: outcome {} at {cell}: {o:?} vs brute force {t:?}",
                        t.z
                    );
                    allowed += space_aware_tolerance(t.mean_distance, t.entropy);
                    sai_kept += t.sai;
                }
                None => sai_rest += t.sai.abs(),
            }
        }
        assert!(
            (got_sai - sai_kept).abs() < allowed,
            "{what}: space-aware at {cell}: {got_sai} vs brute force {sai_kept} over the kept \
             outcomes, allowed {allowed}"
        );
        assert!(
            sai_rest < 1e-8,
            "{what}: space-aware at {cell}: the omitted outcomes weigh {sai_rest}"
        );
        // The per-outcome forecast gives the same expected entropy.
        let f = look.forecast(cell).unwrap();
        assert!(
            (f.expected_entropy() - info).abs() < TOL,
            "{what}: forecast at {cell}: {} vs brute force {info}",
            f.expected_entropy()
        );
        // The outcome weights are the conditioned predictive, scaled by 1 - p_end.
        let mass: f64 = f.outcomes.iter().map(|o| o.weight).sum();
        assert!(
            f.omitted <= 2.0 * OUTCOME_TAIL,
            "{what}: omitted {}",
            f.omitted
        );
        assert!(
            (mass + f.omitted - (1.0 - f.p_end)).abs() < 1e-12,
            "{what}: mass {mass} at {cell}"
        );
    }
}

#[test]
fn objectives_equal_brute_force_for_every_sensor() {
    for kind in SENSORS {
        for (name, field) in [("plume", windy_plume()), ("exponential", exponential())] {
            // 11 columns: one vector block of eight and a tail of three.
            let m = model(11, 5, field, kind);
            let pi = measured_posterior(&m, 3, 6);
            for detection in [1.0, 0.7] {
                check_every_cell(
                    &m,
                    &pi,
                    detection,
                    &format!("{kind:?} {name} d={detection}"),
                );
            }
        }
    }
}

#[test]
fn general_fields_take_the_same_values() {
    for kind in SENSORS {
        let plume = PlumeParams {
            lifetime: 400.0,
            wind: [0.3, -0.2],
            ..PlumeParams::default()
        }
        .validate()
        .unwrap();
        let fast = model(9, 6, Arc::new(plume), kind);
        let slow = model(9, 6, common::opaque(Arc::new(plume)), kind);
        assert!(!slow.is_translation_invariant());
        let pi = measured_posterior(&fast, 11, 5);
        check_every_cell(&slow, &pi, 1.0, &format!("{kind:?} general field"));
        let (a, b) = (
            Lookahead::new(&fast, &pi, 1.0).unwrap(),
            Lookahead::new(&slow, &pi, 1.0).unwrap(),
        );
        for cell in fast.grid().cells() {
            let (x, y) = (
                SpaceAwareInfotaxis::score(&a, cell).unwrap(),
                SpaceAwareInfotaxis::score(&b, cell).unwrap(),
            );
            assert!((x - y).abs() < 1e-12, "{kind:?} {cell}: {x} vs {y}");
        }
    }
}

#[test]
fn isotropic_beliefs_match_brute_force() {
    // OTTO's isotropic-19 model on a smaller grid, after the initial hit at the centre.
    let m = isotropic(9, 1.0, 1.0, 3);
    let grid = m.grid();
    let mut pi = Posterior::uniform_except(grid, &[grid.center()]).unwrap();
    pi.update(&m, grid.center(), 1).unwrap();
    check_every_cell(&m, &pi, 1.0, "isotropic");
}

#[test]
fn poisson_outcomes_stop_where_the_predictive_mass_is_negligible() {
    // Far from every likely source, high counts have no predictive mass: the lookahead stops
    // early, and the objective still equals brute force over all outcomes.
    let m = model(15, 4, windy_plume(), SensorKind::Poisson);
    let pi = measured_posterior(&m, 5, 8);
    let look = Lookahead::new(&m, &pi, 1.0).unwrap();
    let used = m
        .grid()
        .cells()
        .map(|c| look.forecast(c).unwrap().outcomes.len())
        .min()
        .unwrap();
    assert!(
        (used as u32) < m.outcome_count(),
        "{used} of {} outcomes",
        m.outcome_count()
    );
    check_every_cell(&m, &pi, 1.0, "poisson cut-off");
}

#[test]
fn point_masses_give_zero_entropy() {
    let m = model(6, 6, windy_plume(), SensorKind::Truncated);
    let grid = m.grid();
    let target = seek_core::Cell::new(2, 3);
    let pi = Posterior::point_mass(grid, target).unwrap();
    let look = Lookahead::new(&m, &pi, 1.0).unwrap();
    // At the target the search certainly ends: no outcome left.
    let f = look.forecast(target).unwrap();
    assert_eq!(f.p_end, 1.0);
    assert!(f.outcomes.is_empty());
    // Elsewhere the belief stays a point mass, at Manhattan distance from the candidate.
    let f = look.forecast(seek_core::Cell::new(5, 0)).unwrap();
    for o in &f.outcomes {
        assert!(o.entropy.abs() < 1e-12);
        if o.weight > 0.0 {
            assert!((o.mean_distance.unwrap() - 6.0).abs() < 1e-12);
        }
    }
}

#[test]
fn bad_inputs_are_errors() {
    let m = model(4, 4, windy_plume(), SensorKind::Binary);
    let other = Posterior::uniform(seek_core::Grid::new(5, 4).unwrap());
    assert!(Lookahead::new(&m, &other, 1.0).is_err());
    let pi = Posterior::uniform(m.grid());
    assert!(Lookahead::new(&m, &pi, 1.5).is_err());
    let look = Lookahead::new(&m, &pi, 1.0).unwrap();
    assert!(look.forecast(seek_core::Cell::new(4, 0)).is_err());
}

fn sensor_kind() -> impl Strategy<Value = SensorKind> {
    prop_oneof![
        Just(SensorKind::Poisson),
        Just(SensorKind::Binary),
        Just(SensorKind::Truncated)
    ]
}

proptest! {
    // A fixed seed: the same cases every run; failures persist in
    // `tests/lookahead.proptest-regressions` and replay first.
    #![proptest_config(Config {
        cases: 64,
        rng_seed: RngSeed::Fixed(0x5eed_2021),
        ..Config::default()
    })]

    /// Random grids, sensors, beliefs (the seed is part of the input) and detection.
    #[test]
    fn objectives_equal_brute_force_on_random_beliefs(
        w in 1usize..13,
        h in 1usize..6,
        kind in sensor_kind(),
        seed in any::<u64>(),
        measurements in 0usize..10,
        detection in prop_oneof![Just(1.0), 0.05f64..1.0],
    ) {
        let m = model(w, h, windy_plume(), kind);
        let pi = measured_posterior(&m, seed, measurements);
        check_every_cell(&m, &pi, detection, &format!("{w}x{h} {kind:?} seed {seed}"));
    }
}

/// Entropy in bits as OTTO's `_entropy` computes it: cells of probability `<= 1e-10` are
/// skipped.
fn otto_entropy_bits(p: &Posterior) -> f64 {
    p.to_vec()
        .iter()
        .filter(|&&q| q > 1e-10)
        .map(|&q| -q * q.log2())
        .sum()
}

/// OTTO's own values (its `SourceTracking` and `HeuristicPolicy` classes, computed by the
/// helper study of OTTO at commit 1467029): the belief after the first hit `h0` at the centre,
/// and the first candidate move of OTTO's order, `(c - 1, c)`: entropy `H0` (bits), `p_end`,
/// the predictive `p_hit` on the belief with the candidate zeroed, infotaxis' expected entropy
/// (bits) and the space-aware score.
///
/// OTTO's entropy skips cells of probability `<= 1e-10`; ours does not, which moves the
/// entropy-based scores by up to `4e-7` bits here. Recomputing the same objectives by brute force with
/// OTTO's truncated entropy gives OTTO's values to `1e-10`, so that is the whole difference.
#[test]
fn first_decision_matches_otto_reference_values() {
    #[allow(clippy::type_complexity)]
    let cases: [(usize, f64, f64, u32, u32, f64, f64, &[f64], f64, f64); 5] = [
        (
            19,
            1.0,
            1.0,
            3,
            1,
            5.598729700542,
            6.362310265634e-02,
            &[0.8358137822, 0.1364632203, 0.0277229976],
            5.144830179601,
            4.354614093784,
        ),
        (
            19,
            1.0,
            1.0,
            3,
            2,
            3.732303006180,
            1.525328841725e-01,
            &[0.7634870124, 0.1954192235, 0.0410937641],
            3.054202561710,
            2.504307478301,
        ),
        (
            53,
            3.0,
            2.0,
            4,
            1,
            8.651967665237,
            8.255873594865e-03,
            &[0.7815826327, 0.1644407277, 0.0406265523, 0.0133500873],
            8.394930963286,
            7.460528924482,
        ),
        (
            53,
            3.0,
            2.0,
            4,
            2,
            6.559842979968,
            3.861946341782e-02,
            &[0.5889213587, 0.2751614991, 0.0969464726, 0.0389706696],
            6.164303103797,
            5.311552040887,
        ),
        (
            53,
            3.0,
            2.0,
            4,
            3,
            5.042782499272,
            9.293146676875e-02,
            &[0.4698661236, 0.3263214832, 0.1406441690, 0.0631682242],
            4.494944055198,
            3.763634783656,
        ),
    ];
    for (n, lambda, r_dt, k, h0, entropy0, p_end, p_hit, expected_entropy, sai) in cases {
        let m = isotropic(n, lambda, r_dt, k);
        let grid = m.grid();
        let c = grid.center();
        let mut pi = Posterior::uniform_except(grid, &[c]).unwrap();
        pi.update(&m, c, h0).unwrap();
        let what = format!("N = {n}, h0 = {h0}");
        assert!(
            (otto_entropy_bits(&pi) - entropy0).abs() < 1e-10,
            "{what}: H0"
        );
        assert!(
            (pi.entropy_bits() - entropy0).abs() < 1e-6,
            "{what}: H0 {}",
            pi.entropy_bits() - entropy0
        );
        let look = Lookahead::new(&m, &pi, 1.0).unwrap();
        let west = seek_core::Cell::new(c.x - 1, c.y);
        let f = look.forecast(west).unwrap();
        assert!((f.p_end - p_end).abs() < 1e-12, "{what}: p_end {}", f.p_end);
        let got = f.predictive();
        assert_eq!(got.len(), p_hit.len(), "{what}");
        for (g, e) in got.iter().zip(p_hit) {
            assert!((g - e).abs() < 1e-9, "{what}: p_hit {got:?}");
        }
        // Ours (exact entropies) against OTTO's.
        let bits = std::f64::consts::LN_2;
        let info = (Infotaxis::score(&look, west).unwrap() + pi.entropy()) / bits;
        let s = SpaceAwareInfotaxis::score(&look, west).unwrap();
        // The same objectives with OTTO's truncated entropy.
        let mut q = pi.clone();
        q.observe_absence(west, 1.0).unwrap();
        let (mut otto_info, mut otto_sai) = (0.0, 0.0);
        for z in 0..m.outcome_count() {
            let p_hat = q.marginal_likelihood(&m, west, z).unwrap();
            let mut post = q.clone();
            post.update(&m, west, z).unwrap();
            let h = otto_entropy_bits(&post);
            otto_info += (1.0 - p_end) * p_hat * h;
            otto_sai += (1.0 - p_end)
                * p_hat
                * seek_baselines::space_aware_value(post.mean_distance(west, true), h);
        }
        assert!(
            (info - expected_entropy).abs() < 1e-6,
            "{what}: infotaxis {info}"
        );
        assert!((s - sai).abs() < 1e-6, "{what}: space-aware {s}");
        assert!(
            (otto_info - expected_entropy).abs() < 1e-10,
            "{what}: {otto_info}"
        );
        assert!((otto_sai - sai).abs() < 1e-10, "{what}: {otto_sai}");
    }
}

#[test]
fn batches_give_the_same_bits_as_single_cells() {
    // The policies evaluate their successors in groups of four; tests and users may ask for
    // one cell. Every sum is accumulated per candidate in the same order, so the two agree
    // exactly, for each sensor (the categorical ones take the complement rule for their last
    // outcome) and for five candidates (a group of four and one of one).
    for kind in SENSORS {
        let m = model(12, 9, windy_plume(), kind);
        let pi = measured_posterior(&m, 17, 6);
        for detection in [1.0, 0.8] {
            let look = Lookahead::new(&m, &pi, detection).unwrap();
            let cells: Vec<_> = seek_core::Motion::new(seek_core::Connectivity::Four, true)
                .successors(m.grid(), seek_core::Cell::new(5, 4))
                .map(|(_, c)| c)
                .collect();
            assert_eq!(cells.len(), 5);
            let f = look.forecasts(&cells).unwrap();
            let p = look.predictives(&cells).unwrap();
            let e = look.entropy_changes(&cells).unwrap();
            for (i, &c) in cells.iter().enumerate() {
                assert_eq!(f[i], look.forecast(c).unwrap(), "{kind:?} {c}");
                assert_eq!(p[i], look.predictive(c).unwrap(), "{kind:?} {c}");
                assert_eq!(e[i].to_bits(), look.entropy_change(c).unwrap().to_bits());
            }
        }
    }
}

/// The case that showed why space-aware infotaxis is compared within its conditioning (found
/// by a run with a random seed): a 5 x 1 grid, Poisson counts, detection 0.05, where at
/// `(0, 0)` an updated belief collapses next to the candidate, so that `log2` of a small
/// argument turns rounding-level differences in the entropy into more than `TOL` in the
/// objective; the per-outcome entropies and distances agree to `TOL`, and the objective
/// within what that allows.
#[test]
fn space_aware_is_compared_within_its_conditioning() {
    let m = model(5, 1, windy_plume(), SensorKind::Poisson);
    let pi = measured_posterior(&m, 14_475_254_351_685_572_776, 4);
    let cell = seek_core::Cell::new(0, 0);
    let look = Lookahead::new(&m, &pi, 0.05).unwrap();
    let (_, _, full) = brute_force(&m, &pi, cell, 0.05);
    let got = SpaceAwareInfotaxis::score(&look, cell).unwrap();
    assert!(
        (got - full).abs() > TOL,
        "a plain comparison would have passed"
    );
    let worst = brute_force_terms(&m, &pi, cell, 0.05)
        .iter()
        .map(|t| space_aware_tolerance(t.mean_distance, t.entropy))
        .fold(0.0, f64::max);
    assert!(worst > 100.0 * TOL, "no ill-conditioned outcome: {worst}");
    check_every_cell(&m, &pi, 0.05, "5x1 Poisson, detection 0.05");
}

/// A candidate holding almost all of the belief (`pi(x') = 1 - 2.1e-8`, detection 1; found
/// by a run with a random seed): `1 - p_end` keeps only about eight correct digits of the
/// mass left, which showed as a 2.7e-9 error in the entrotaxis objective before the
/// lookahead summed that rest instead.
#[test]
fn a_candidate_holding_almost_all_the_belief_keeps_its_rest_exact() {
    let m = model(8, 1, windy_plume(), SensorKind::Poisson);
    let pi = measured_posterior(&m, 1_436_477_836_901_321_890, 6);
    let cell = seek_core::Cell::new(0, 0);
    assert!(pi.prob(cell) > 1.0 - 1e-7 && pi.prob(cell) < 1.0);
    check_every_cell(&m, &pi, 1.0, "8x1 Poisson, a near-certain candidate");
}

/// The case of a run at ten times the case count (8 x 1, truncated counts, detection 1):
/// the candidate (2, 0) holds all but 1.1e-6 of the belief, and the complement rule took the
/// last outcome's weight as `sum pi - pi(x')` less the other outcomes' weights, where that
/// difference of two numbers near one keeps only about ten digits of the rest: the weight was
/// 3.2e-8 off relative, which entrotaxis' predictive, normalised by the rest, showed as 3.9e-10
/// in the objective. The objective itself is well conditioned (a relative change `eta` of every
/// `pi` moves it by at most about `2 eta (H + 1)`), so the tolerance stays and the rest is
/// summed there instead.
#[test]
fn the_complement_rule_keeps_the_rest_exact_under_a_near_certain_candidate() {
    let m = model(8, 1, windy_plume(), SensorKind::Truncated);
    let pi = measured_posterior(&m, 7_170_530_737_150_402_961, 6);
    let cell = seek_core::Cell::new(2, 0);
    assert!(pi.prob(cell) > 1.0 - 2e-6 && pi.prob(cell) < 1.0 - 1e-6);
    check_every_cell(&m, &pi, 1.0, "8x1 truncated, a near-certain candidate");
    // Every outcome's weight to the brute force's within 1e-12 relative (the brute force
    // renormalises, so weights are compared relative to their sum).
    let look = Lookahead::new(&m, &pi, 1.0).unwrap();
    let f = look.predictive(cell).unwrap();
    let terms = brute_force_terms(&m, &pi, cell, 1.0);
    let (got, want): (f64, f64) = (
        f.outcomes.iter().map(|o| o.weight).sum(),
        terms.iter().map(|t| t.weight).sum(),
    );
    for (o, t) in f.outcomes.iter().zip(&terms) {
        let rel = (o.weight / got - t.weight / want).abs() / (t.weight / want);
        assert!(rel < 1e-12, "outcome {}: relative error {rel:e}", o.z);
    }
}
