//! Experiment configurations (SPEC section 9): TOML in, a validated [`Experiment`] out.
//!
//! One validation step, complete before any episode runs: the document is parsed (syntax
//! errors carry their line), `[sweep]` is expanded into variants, each variant is
//! deserialised with `deny_unknown_fields` everywhere and its field, sensor and policies
//! are built by the entries of the [`Registry`] they name. Every error names the key, its
//! value and the line of the document where the key (or the swept value) is written: a
//! constructor reports the key inside its own table, and this module adds the table's path
//! and finds the line.
//!
//! | file | job |
//! |---|---|
//! | `document.rs` | the text with its spans: the line of a key |
//! | `sweep.rs` | `[sweep]` expanded into labelled variants |
//! | `scenario.rs`, `model.rs` | `[scenario]` and its model tables, built into a `Scenario` |
//! | `placement.rs` | where the source and the robots are (cells, words, a team's starts) |
//! | `prior.rs` | priors on field keys (SPEC section 13) |
//! | `variant.rs` | one variant deserialised and built, policies included |
//! | `problem.rs`, `locate.rs` | a refused key, and where it is written |

mod document;
mod locate;
mod model;
mod placement;
pub(crate) mod prior;
mod problem;
pub(crate) mod scenario;
mod sources;
mod sweep;
mod variant;

use std::path::Path;

use toml::Value;

pub use model::ModelSpec;
pub use scenario::{
    InitialMeasurementParam, ScenarioParams, SourceEstimatorParam, SourceParam, StartParam,
    StartsParam, TeamParam,
};
pub use sources::DEFAULT_PARTICLES;

use crate::experiment::Experiment;
use crate::registry::Registry;
use crate::{Error, Result};
use document::Document;
use locate::locate;
use variant::{VariantParams, build_variant, default_models};

/// Values the command line sets over the file's (`--episodes`, `--seed`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Overrides {
    /// Episodes per (scenario, policy), for every variant.
    pub episodes: Option<u64>,
    /// The master seed.
    pub seed: Option<u64>,
}

/// Parses and validates a configuration held in `text`; `origin` names it in errors.
///
/// # Errors
/// [`Error::Config`] naming the file, line, key and value.
pub fn parse_experiment(
    text: &str,
    origin: &str,
    overrides: Overrides,
    registry: &Registry,
) -> Result<Experiment> {
    let (doc, document) = Document::parse(text, origin)?;
    // A world's relative paths start at the configuration's folder (`origin` is its path
    // when it was read from a file; otherwise the working directory).
    let base_dir = Path::new(origin).parent().unwrap_or(Path::new(""));
    let mut base = document.clone();
    let sweep = base.remove("sweep");
    let raws =
        sweep::expand(&base, sweep.as_ref()).map_err(|p| locate(&doc, &document, None, p))?;
    let mut variants = Vec::with_capacity(raws.len());
    let mut first: Option<VariantParams> = None;
    for mut raw in raws {
        default_models(&mut raw.table, registry);
        if let Some(n) = overrides.episodes {
            raw.table
                .insert("episodes".into(), Value::Integer(clamp_i64(n)));
        }
        if let Some(s) = overrides.seed {
            raw.table
                .insert("seed".into(), Value::Integer(clamp_i64(s)));
        }
        let (params, variant) = build_variant(&raw, registry, base_dir)
            .map_err(|p| locate(&doc, &document, Some(&raw), p))?;
        if first.is_none() {
            first = Some(params);
        }
        variants.push(variant);
    }
    let first = first.expect("a sweep has at least one variant");
    // A seed above i64::MAX cannot be written in TOML; `--seed` may give one.
    let seed = overrides.seed.unwrap_or(first.seed);
    Ok(Experiment::new(first.name, seed, variants))
}

fn clamp_i64(n: u64) -> i64 {
    i64::try_from(n).unwrap_or(i64::MAX)
}

/// Reads and validates the configuration file at `path`.
///
/// # Errors
/// The file cannot be read, or [`Error::Config`].
pub fn load_experiment(
    path: &Path,
    overrides: Overrides,
    registry: &Registry,
) -> Result<Experiment> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_experiment(&text, &path.display().to_string(), overrides, registry)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ConfigError;
    use seek_core::ParamError;

    #[derive(Debug)]
    struct Still;

    impl seek_policy::Policy for Still {
        fn plan(
            &self,
            s: &seek_policy::SearchState<'_>,
            _: &mut dyn rand::Rng,
        ) -> seek_policy::Result<seek_policy::Plan> {
            Ok(seek_policy::Plan::new(vec![s.robot]))
        }

        fn can_plan_team(&self) -> bool {
            false
        }
    }

    #[derive(serde::Serialize, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct StillParams {
        #[serde(default)]
        alpha: f64,
    }

    fn registry() -> Registry {
        Registry::standard().with_policy("still", "stays", |p: StillParams, _: &Registry| {
            if (0.0..=1.0).contains(&p.alpha) {
                Ok(Box::new(Still) as Box<dyn seek_policy::Policy>)
            } else {
                Err(ParamError::new("alpha", p.alpha, "must be in [0, 1]"))
            }
        })
    }

    const BASE: &str = r#"name = "t"
episodes = 2
seed = 5

[scenario]
grid = [9, 7]
start = [0, 0]
source = [8, 6]

[scenario.field]
model = "plume"
wind = [0.0, 0.0]

[policies.a]
kind = "still"

[policies.b]
kind = "still"
alpha = 0.5
"#;

    fn parse(text: &str) -> Result<Experiment> {
        parse_experiment(text, "t.toml", Overrides::default(), &registry())
    }

    fn config_error(text: &str) -> ConfigError {
        match parse(text) {
            Err(Error::Config(e)) => *e,
            other => panic!("expected a configuration error, got {other:?}"),
        }
    }

    #[test]
    fn a_team_of_a_policy_that_cannot_plan_for_one_is_refused() {
        let team = BASE.replace("start = [0, 0]", "start = [0, 0]\nrobots = 2");
        let e = config_error(&team);
        assert_eq!(e.key.as_deref(), Some("policies.a.kind"));
        assert!(e.to_string().contains("scenario.robots = 2"), "{e}");
        assert!(parse(BASE).is_ok());
    }

    #[test]
    fn a_plain_configuration_has_one_default_variant() {
        let e = parse(BASE).unwrap();
        assert_eq!((e.name.as_str(), e.seed), ("t", 5));
        assert_eq!(e.variants.len(), 1);
        let v = &e.variants[0];
        assert_eq!((v.label.as_str(), v.episodes), ("default", 2));
        let names: Vec<&str> = v.policies.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names, ["a", "b"], "policies keep the file's order");
        assert_eq!(e.jobs().len(), 4);
        assert_eq!(v.scenario.model().grid().width(), 9);
    }

    #[test]
    fn overrides_replace_episodes_and_seed() {
        let o = Overrides {
            episodes: Some(7),
            seed: Some(u64::MAX),
        };
        let e = parse_experiment(BASE, "t.toml", o, &registry()).unwrap();
        assert_eq!((e.variants[0].episodes, e.seed), (7, u64::MAX));
    }

    #[test]
    fn sweeps_make_labelled_variants() {
        let text = format!(
            "{BASE}\n[sweep]\n\"scenario.field.wind\" = [[0.0, 0.0], [0.0, 1.0]]\n\"policies.b.alpha\" = [0.1, 0.9]\n"
        );
        let e = parse(&text).unwrap();
        let labels: Vec<&str> = e.variants.iter().map(|v| v.label.as_str()).collect();
        assert_eq!(
            labels,
            [
                "wind=[0,0] alpha=0.1",
                "wind=[0,0] alpha=0.9",
                "wind=[0,1] alpha=0.1",
                "wind=[0,1] alpha=0.9"
            ]
        );
        assert_eq!(
            e.variants[3].policies[1].params["alpha"].as_float(),
            Some(0.9)
        );
        let resolved = e.resolved();
        assert_eq!(resolved["variants"][2]["label"], "wind=[0,1] alpha=0.1");
        assert_eq!(
            resolved["variants"][2]["scenario"]["field"]["wind"],
            serde_json::json!([0.0, 1.0])
        );
        let layout = crate::Layout::from_resolved(&resolved).unwrap();
        assert_eq!(layout, e.layout());
    }

    #[test]
    fn errors_name_file_line_key_and_value() {
        let e = config_error(&BASE.replace("grid = [9, 7]", "grid = [9, 7]\ncolour = 3"));
        assert_eq!(
            (e.line, e.key.as_deref(), e.value.as_deref()),
            (Some(7), Some("scenario.colour"), Some("3"))
        );
        assert!(
            e.to_string()
                .starts_with("t.toml:7: scenario.colour = 3: unknown field")
        );
        let e = config_error(&BASE.replace("episodes = 2", "episodes = \"two\""));
        assert_eq!((e.line, e.key.as_deref()), (Some(2), Some("episodes")));
        assert!(e.message.contains("invalid type"), "{}", e.message);
        // Found by fuzzing: a run lays out every job first, and 10^10 episodes asked for
        // half a terabyte there.
        let e = config_error(&BASE.replace("episodes = 2", "episodes = 10000000000"));
        assert_eq!(
            e.to_string(),
            "t.toml:2: episodes = 10000000000: must be <= 1000000, got 10000000000"
        );
        let e = config_error(&BASE.replace("start = [0, 0]", "start = [9, 0]"));
        assert_eq!(
            e.to_string(),
            "t.toml:7: scenario.start = [9, 0]: must be a cell of the 9 x 7 grid, got [9, 0]"
        );
        let e = config_error(&BASE.replace("alpha = 0.5", "alpha = 2"));
        assert_eq!(
            e.to_string(),
            "t.toml:19: policies.b.alpha = 2: must be in [0, 1], got 2"
        );
        let e = config_error(&BASE.replace("wind = [0.0, 0.0]", "wind = [0.0, \"x\"]"));
        assert_eq!(
            (e.line, e.key.as_deref()),
            (Some(12), Some("scenario.field.wind"))
        );
        let e = config_error(&BASE.replace("kind = \"still\"\n\n", "kind = \"walk\"\n\n"));
        assert_eq!(e.key.as_deref(), Some("policies.a.kind"));
        assert!(
            e.message.contains("unknown policy kind \"walk\""),
            "{}",
            e.message
        );
        assert!(e.message.contains("still (stays)"), "{}", e.message);
        let e = config_error(&BASE.replace("name = \"t\"", "name = \"../t\""));
        assert_eq!(e.key.as_deref(), Some("name"));
    }

    #[test]
    fn errors_in_swept_values_point_into_the_sweep() {
        let text = format!("{BASE}\n[sweep]\n\"scenario.start\" = [\n  [0, 1],\n  [0, 99],\n]\n");
        let e = config_error(&text);
        assert_eq!(e.key.as_deref(), Some("scenario.start"));
        assert_eq!(e.value.as_deref(), Some("[0, 99]"));
        assert_eq!(e.line, Some(24), "the line of the second element: {e}");
        let text = format!(
            "{BASE}\n[sweep]\nscenario = [\n  {{ label = \"x\" }},\n  {{ label = \"y\", field = {{ lifetime = -1.0 }} }},\n]\n"
        );
        let e = config_error(&text);
        assert_eq!(e.key.as_deref(), Some("scenario.field.lifetime"));
        assert_eq!(e.line, Some(24), "{e}");
        // A base value merged under a swept table is found in the base.
        let text = format!(
            "{}\n[sweep]\nscenario = [{{ label = \"x\" }}, {{ label = \"y\" }}]\n",
            BASE.replace("[9, 7]", "[0, 7]")
        );
        let e = config_error(&text);
        assert_eq!((e.key.as_deref(), e.line), (Some("scenario.grid"), Some(6)));
    }

    #[test]
    fn field_and_sensor_tables_default_their_model() {
        let text = format!("{BASE}\n[sweep]\n\"scenario.sensor.dt\" = [1.0, 2.0]\n")
            .replace("model = \"plume\"\n", "");
        let e = parse(&text).unwrap();
        let sensor = &e.variants[1].params.sensor;
        assert_eq!(sensor.model, "poisson");
        assert_eq!(sensor.params["dt"].as_float(), Some(2.0));
        assert_eq!(e.variants[0].params.field.model, "plume");
    }

    #[test]
    fn blmpc_terms_are_looked_up_and_located() {
        let with_terms = |terms: &str| {
            BASE.replace(
                "[policies.a]\nkind = \"still\"",
                &format!("[policies.a]\nkind = \"blmpc\"\nterms = [\n{terms}\n]"),
            )
        };
        let ok = parse(&with_terms(
            "  { term = \"detection\" },\n  { term = \"information\", weight = 2.0 },",
        ))
        .unwrap();
        assert_eq!(ok.variants[0].policies[0].kind, "blmpc");
        let e = config_error(&with_terms(
            "  { term = \"detection\" },\n  { term = \"terminal\", lambda = -1.0 },",
        ));
        assert_eq!(
            e.to_string(),
            "t.toml:18: policies.a.terms[1].lambda = -1.0: must be finite and >= 0, got -1"
        );
        let e = config_error(&with_terms("  { term = \"detection\", beta = 1 },"));
        assert_eq!(
            (e.line, e.key.as_deref(), e.value.as_deref()),
            (Some(17), Some("policies.a.terms[0].beta"), Some("1"))
        );
        let e = config_error(&with_terms("  { term = \"reward\" },"));
        assert_eq!(e.key.as_deref(), Some("policies.a.terms[0].term"));
        assert!(
            e.message.contains("unknown reward term \"reward\"")
                && e.message.contains("information ("),
            "{}",
            e.message
        );
        let both = with_terms("  { term = \"detection\" },")
            .replace("kind = \"blmpc\"\n", "kind = \"blmpc\"\nlambda = 0.5\n");
        let e = config_error(&both);
        assert_eq!(e.key.as_deref(), Some("policies.a.terms"));
        assert!(e.message.contains("lambda"), "{}", e.message);
        let e = config_error(&with_terms("  \"detection\","));
        assert_eq!(e.key.as_deref(), Some("policies.a.terms"));
        assert!(e.message.contains("list of tables"), "{}", e.message);
    }

    #[test]
    fn missing_pieces_are_named() {
        let e = config_error(&BASE.replace("seed = 5\n", ""));
        assert_eq!(e.key.as_deref(), Some("seed"));
        assert!(e.message.contains("missing"), "{e}");
        let no_policies = BASE.split("[policies.a]").next().unwrap();
        let e = config_error(no_policies);
        assert_eq!(e.key.as_deref(), Some("policies"));
        let e = config_error(&BASE.replace("[policies.b]\nkind = \"still\"\n", "[policies.b]\n"));
        assert_eq!(e.key.as_deref(), Some("policies.b.kind"));
    }
}
