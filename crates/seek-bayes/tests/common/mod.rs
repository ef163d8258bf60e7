//! Strategies shared by the estimator's property tests.

#![allow(dead_code, unreachable_pub)]

use std::sync::Arc;

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use seek_bayes::ObservationModel;
use seek_core::Grid;
use seek_field::{
    BinarySensor, ExponentialParams, Field, PlumeParams, PoissonSensor, Sensor, TruncatedSensor,
};

/// A fixed-seed configuration: CI runs the same cases every time, failures persist in
/// `proptest-regressions/` and replay.
pub fn config(cases: u32) -> Config {
    Config {
        cases,
        rng_seed: RngSeed::Fixed(0x5eed_2021),
        ..Config::default()
    }
}

/// A plume with random diffusivity, lifetime, wind and sensor size (always valid: the
/// sensor is kept below half the plume's travel distance).
pub fn plume() -> impl Strategy<Value = PlumeParams> {
    (
        0.2f64..4.0,
        5.0f64..3000.0,
        -1.5f64..1.5,
        -1.5f64..1.5,
        0.2f64..1.5,
        0.05f64..3.0,
    )
        .prop_map(
            |(diffusivity, lifetime, vx, vy, sensor_size, release_rate)| {
                let speed2 = vx * vx + vy * vy;
                let gamma = (diffusivity * lifetime
                    / (1.0 + speed2 * lifetime / (4.0 * diffusivity)))
                    .sqrt();
                PlumeParams {
                    release_rate,
                    lifetime,
                    diffusivity,
                    wind: [vx, vy],
                    wind_angle: 0.0,
                    sensor_size: sensor_size.min(0.5 * gamma),
                }
            },
        )
}

/// A field: a plume or an exponential decay.
pub fn field() -> impl Strategy<Value = Arc<dyn Field>> {
    prop_oneof![
        plume().prop_map(|p| Arc::new(p.validate().unwrap()) as Arc<dyn Field>),
        (0.05f64..3.0, 0.3f64..8.0).prop_map(|(release_rate, length)| {
            Arc::new(
                ExponentialParams {
                    release_rate,
                    length,
                }
                .validate()
                .unwrap(),
            ) as Arc<dyn Field>
        }),
    ]
}

/// One of the three sensor models with a random `dt` (and `K`).
pub fn sensor() -> impl Strategy<Value = Arc<dyn Sensor>> {
    prop_oneof![
        (0.5f64..10.0).prop_map(|dt| Arc::new(PoissonSensor::new(dt).unwrap()) as Arc<dyn Sensor>),
        (0.5f64..10.0).prop_map(|dt| Arc::new(BinarySensor::new(dt).unwrap()) as Arc<dyn Sensor>),
        (0.5f64..10.0, 2u32..6)
            .prop_map(|(dt, k)| Arc::new(TruncatedSensor::new(dt, k).unwrap()) as Arc<dyn Sensor>),
    ]
}

/// A random observation model on a `w x h` grid.
pub fn model(w: usize, h: usize) -> impl Strategy<Value = ObservationModel> {
    (field(), sensor())
        .prop_map(move |(f, s)| ObservationModel::new(Grid::new(w, h).unwrap(), f, s).unwrap())
}

/// Maps a raw count into the sensor's outcomes.
pub fn outcome(model: &ObservationModel, raw: u32) -> u32 {
    match model.sensor().categories() {
        Some(k) => raw % k,
        None => raw,
    }
}

/// Raw counts: mostly small, sometimes extreme.
pub fn raw_count() -> impl Strategy<Value = u32> {
    prop_oneof![8 => 0u32..12, 1 => 1_000u32..1_000_000]
}
