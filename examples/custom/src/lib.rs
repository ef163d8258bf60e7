//! `beacon-search`: how a crate outside `seek` adds a field, a sensor, a BLMPC reward term
//! and a policy of its own, and runs them from TOML with the whole `seek` command line.
//!
//! | extension point | the new file | configuration |
//! |---|---|---|
//! | field | `beacon.rs`: [`BeaconParams`] -> [`Beacon`] | `[scenario.field] model = "beacon"` |
//! | sensor | `noisy.rs`: [`NoisyParams`] -> [`Noisy`] | `[scenario.sensor] model = "noisy-poisson"` |
//! | reward term | `near_map.rs`: [`NearMapParams`] -> [`NearMap`] | `terms = [..., { term = "near-map", weight = 0.01 }]` |
//! | policy | `toward_map.rs`: [`TowardMapParams`] -> [`TowardMap`] | `[policies.NAME] kind = "toward-map"` |
//!
//! Each parameter struct deserialises with `deny_unknown_fields` and validates once into
//! its model, returning a [`seek_core::ParamError`] that names the key; [`registry`] adds
//! the four to the standard registry, and `main.rs` hands that registry to
//! [`seek_runner::cli::main`]. `beacon.toml` beside this crate uses all four:
//!
//! ```sh
//! cargo run --release -p beacon-search -- run examples/custom/beacon.toml
//! cargo run --release -p beacon-search -- check --list
//! ```

mod beacon;
mod near_map;
mod noisy;
mod toward_map;

pub use beacon::{Beacon, BeaconParams};
pub use near_map::{NearMap, NearMapParams};
pub use noisy::{Noisy, NoisyParams};
pub use toward_map::{TowardMap, TowardMapParams};

use seek_plan::BlmpcParams;
use seek_runner::Registry;

/// The standard registry with this crate's field, sensor, reward term and policy.
#[must_use]
pub fn registry() -> Registry {
    Registry::standard()
        .with_field(
            "beacon",
            "a radio beacon, strength / (1 + (d / range)^2)",
            |p: BeaconParams| Ok(Box::new(p.validate()?)),
        )
        .with_sensor(
            "noisy-poisson",
            "Poisson counts with false alarms",
            |p: NoisyParams| Ok(Box::new(p.validate()?)),
        )
        .with_term(
            "near-map",
            "-weight |x_I - MAP|: end near the most probable cell",
            |p: NearMapParams, _: &BlmpcParams| Ok(Box::new(p.validate()?)),
        )
        .with_policy(
            "toward-map",
            "walks toward the most probable cell",
            |p: TowardMapParams, _: &Registry| Ok(Box::new(p.validate()?)),
        )
}
