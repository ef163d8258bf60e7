//! `configs/otto-isotropic-{19,53}.toml` describe SPEC section 10's cases: their field,
//! sensor and policy tables parse into the workspace's types with the protocol's values
//! (the two infotaxis policies, and the tree search of issue 18).
//! (The scenario's own keys are the runner's to check.)

use seek_baselines::{InfotaxisParams, SpaceAwareInfotaxisParams, TreeSearchParams};
use seek_field::{PlumeParams, TruncatedParams};

/// The table without its `model` or `kind` key, which must be `name`.
fn named(value: &toml::Value, tag: &str, name: &str) -> toml::Value {
    let mut table = value.as_table().unwrap().clone();
    assert_eq!(
        table
            .remove(tag)
            .and_then(|v| v.as_str().map(str::to_owned))
            .as_deref(),
        Some(name)
    );
    toml::Value::Table(table)
}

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
    let field: PlumeParams = named(&scenario["field"], "model", "plume")
        .try_into()
        .unwrap();
    assert_eq!(field, PlumeParams::isotropic(lambda, r_dt, 1.0));
    let sensor: TruncatedParams = named(&scenario["sensor"], "model", "truncated")
        .try_into()
        .unwrap();
    assert_eq!(
        sensor,
        TruncatedParams {
            dt: 1.0,
            categories: k
        }
    );
    let policies = doc["policies"].as_table().unwrap();
    let info: InfotaxisParams = named(&policies["infotaxis"], "kind", "infotaxis")
        .try_into()
        .unwrap();
    assert_eq!(info, InfotaxisParams::default());
    let sai: SpaceAwareInfotaxisParams = named(
        &policies["space-aware-infotaxis"],
        "kind",
        "space-aware-infotaxis",
    )
    .try_into()
    .unwrap();
    assert_eq!(sai, SpaceAwareInfotaxisParams::default());
    // Issue 18's tree search, two steps ahead, everything else its defaults.
    let tree: TreeSearchParams = named(&policies["tree-search"], "kind", "tree-search")
        .try_into()
        .unwrap();
    assert_eq!(
        tree,
        TreeSearchParams {
            depth: 2,
            ..TreeSearchParams::default()
        }
    );
    assert_eq!(policies.len(), 3);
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
