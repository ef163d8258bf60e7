//! `configs/otto-isotropic-{19,53}.toml` describe SPEC section 10's cases: their field,
//! sensor and policy tables parse into the workspace's types with the protocol's values.
//! (The scenario's own keys are the runner's to check.)

use seek_baselines::{BaselineParams, InfotaxisParams, SpaceAwareInfotaxisParams};
use seek_field::{FieldSpec, PlumeParams, SensorSpec};

fn check(text: &str, n: i64, lambda: f64, r_dt: f64, k: u32, cap: i64) {
    let doc: toml::Table = toml::from_str(text).unwrap();
    assert_eq!(doc["episodes"].as_integer(), Some(10_000));
    let scenario = doc["scenario"].as_table().unwrap();
    let grid: Vec<i64> = scenario["grid"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_integer().unwrap())
        .collect();
    assert_eq!(grid, [n, n]);
    for (key, value) in [
        ("start", "center"),
        ("source", "posterior"),
        ("initial_measurement", "positive"),
    ] {
        assert_eq!(scenario[key].as_str(), Some(value), "{key}");
    }
    assert_eq!(scenario["stay"].as_bool(), Some(false));
    assert_eq!(scenario["connectivity"].as_integer(), Some(4));
    assert_eq!(scenario["max_steps"].as_integer(), Some(cap));
    let field: FieldSpec = scenario["field"].clone().try_into().unwrap();
    assert_eq!(
        field,
        FieldSpec::Plume(PlumeParams::isotropic(lambda, r_dt, 1.0))
    );
    let sensor: SensorSpec = scenario["sensor"].clone().try_into().unwrap();
    assert_eq!(
        sensor,
        SensorSpec::Truncated {
            dt: 1.0,
            categories: k
        }
    );
    let policies = doc["policies"].as_table().unwrap();
    let info: BaselineParams = policies["infotaxis"].clone().try_into().unwrap();
    assert_eq!(info, BaselineParams::Infotaxis(InfotaxisParams::default()));
    let sai: BaselineParams = policies["space-aware-infotaxis"]
        .clone()
        .try_into()
        .unwrap();
    assert_eq!(
        sai,
        BaselineParams::SpaceAwareInfotaxis(SpaceAwareInfotaxisParams::default())
    );
    assert_eq!(policies.len(), 2);
}

#[test]
fn isotropic_configs_match_spec_section_10() {
    check(
        include_str!("../../../configs/otto-isotropic-19.toml"),
        19,
        1.0,
        1.0,
        3,
        642,
    );
    check(
        include_str!("../../../configs/otto-isotropic-53.toml"),
        53,
        3.0,
        2.0,
        4,
        2188,
    );
}
