//! The worlds of SPEC section 12 (`[scenario.world] kind = ...`): the model with keys changed,
//! the puff plume, and the replay of a recorded movie.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::Deserialize;
use toml::{Table, Value};

use seek_bayes::ObservationModel;
use seek_core::Grid;
use seek_field::{Field, Sensor, WithBackground};
use seek_sim::{
    ModelWorld, Movie, ParameterPrior, PriorWorld, PuffParams, ReplayWorld, SourceValues, World,
};

use super::{Built, Kinds, Seg, TableError, from_table, type_name};
use crate::config::ModelSpec;
use crate::config::prior::{FieldPriors, Prior, field_at, world_field_at};

/// What a world is built against: the robot's model as the configuration resolved it, and
/// where relative paths start.
#[derive(Debug, Clone)]
pub struct WorldContext {
    /// The scenario's grid.
    pub grid: Grid,
    /// The robot's `[scenario.field]`, every key resolved.
    pub field: ModelSpec,
    /// The robot's `[scenario.sensor]`, every key resolved, without the estimator's remedies
    /// (`background`, `temper`).
    pub sensor: ModelSpec,
    /// The folder of the configuration file: a replay's `path` is relative to it.
    pub base: PathBuf,
    /// The field models a world of kind `model` may name.
    pub fields: Kinds<dyn Field>,
    /// The sensor models a world of kind `model` may name.
    pub sensors: Kinds<dyn Sensor>,
}

/// The model's table with the world's keys written over it: the same model unless the
/// world names another (`model = "exponential"`), whose keys then start from its defaults.
fn overlay(base: &ModelSpec, over: Option<&Value>, key: &str) -> Result<ModelSpec, TableError> {
    let Some(over) = over else {
        return Ok(base.clone());
    };
    let Some(over) = over.as_table() else {
        return Err(TableError::at(
            key,
            format!(
                "must be a table of keys to change, not a {}",
                type_name(over)
            ),
        ));
    };
    let mut spec = base.clone();
    if let Some(model) = over.get("model") {
        let Some(model) = model.as_str() else {
            return Err(TableError::at("model", "must be a model name (a string)")
                .within([Seg::Key(key.into())]));
        };
        if model != base.model {
            spec = ModelSpec::named(model);
        }
    }
    for (k, v) in over {
        if k != "model" {
            spec.params.insert(k.clone(), v.clone());
        }
    }
    Ok(spec)
}

/// `kind = "model"` for a robot with priors on its field: the world's field has the world's
/// value of each parameter with a prior, or, where the world sets none, one drawn from the
/// prior per episode ([`PriorWorld`]); the episodes report the world's values as the truth.
fn prior_model_world(
    ctx: &WorldContext,
    robot_priors: FieldPriors,
    mut field_spec: ModelSpec,
    sensor_spec: ModelSpec,
) -> Result<Built<dyn World>, TableError> {
    let in_field = |e: TableError| e.within([Seg::Key("field".into())]);
    let world_priors = FieldPriors::of(&field_spec.params).map_err(in_field)?;
    let value = |key: &str, prior: Option<Prior>| -> Result<ParameterPrior, TableError> {
        match (prior, field_spec.params.get(key)) {
            (Some(p), _) => Ok(p.draw()),
            (None, Some(v)) => v
                .as_float()
                .or_else(|| v.as_integer().map(|i| i as f64))
                .map(ParameterPrior::Fixed)
                .ok_or_else(|| {
                    in_field(TableError::at(
                        key,
                        format!("must be a number, not a {}", type_name(v)),
                    ))
                }),
            (None, None) => Ok(ParameterPrior::Fixed(if key == "wind_angle" {
                0.0
            } else {
                1.0
            })),
        }
    };
    let release_rate = value("release_rate", world_priors.release_rate)?;
    let wind_angle = value("wind_angle", world_priors.wind_angle)?;
    let (sensor, sensor_params) = build_sensor(&ctx.sensors, &sensor_spec)
        .map_err(|e| e.within([Seg::Key("sensor".into())]))?;
    let reported = (
        robot_priors.release_rate.is_some(),
        robot_priors.wind_angle.is_some(),
    );
    let world: Box<dyn World> = match (release_rate, wind_angle) {
        (ParameterPrior::Fixed(q), ParameterPrior::Fixed(a)) => {
            // Every estimated parameter set by the world: one model, built once.
            let (field, params) =
                field_at(&ctx.fields, &field_spec, robot_priors, (q, a)).map_err(in_field)?;
            field_spec.params = params;
            let model = ObservationModel::new(ctx.grid, field, sensor)
                .map_err(|e| TableError::at("field", e.to_string()))?;
            Box::new(ModelWorld::new(Arc::new(model)).with_truth(SourceValues {
                release_rate: reported.0.then_some(q),
                wind_angle: reported.1.then_some(a),
            }))
        }
        _ => {
            let field_at = world_field_at(ctx.fields.clone(), field_spec.clone(), robot_priors);
            Box::new(
                PriorWorld::new(release_rate, wind_angle, field_at, sensor)
                    .map_err(|e| TableError::at("field", e))?
                    .reporting(reported.0, reported.1),
            )
        }
    };
    Ok(Built {
        value: world,
        params: resolved_model_world(field_spec, sensor_spec.model, sensor_params),
    })
}

/// What a world of kind `model` resolves to: its field and sensor tables, every key written.
fn resolved_model_world(field: ModelSpec, sensor_model: String, sensor_params: Table) -> Table {
    let mut resolved = Table::new();
    resolved.insert("field".into(), Value::Table(field.to_table()));
    let sensor = ModelSpec {
        model: sensor_model,
        params: sensor_params,
    };
    resolved.insert("sensor".into(), Value::Table(sensor.to_table()));
    resolved
}

/// A sensor table's `background` (hits per second added everywhere), removed from `params`.
///
/// # Errors
/// `background` not a finite number `>= 0`.
pub(crate) fn take_background(params: &mut Table) -> Result<Option<f64>, TableError> {
    let Some(v) = params.remove("background") else {
        return Ok(None);
    };
    let b = v
        .as_float()
        .or_else(|| v.as_integer().map(|i| i as f64))
        .ok_or_else(|| {
            TableError::at(
                "background",
                format!(
                    "must be a number of hits per second, not a {}",
                    type_name(&v)
                ),
            )
        })?;
    if !(b >= 0.0 && b.is_finite()) {
        return Err(TableError::at(
            "background",
            format!("must be a finite number >= 0, got {b}"),
        ));
    }
    Ok(Some(b))
}

/// The sensor of `spec`, with its `background` when it has one.
pub(crate) fn build_sensor(
    sensors: &Kinds<dyn Sensor>,
    spec: &ModelSpec,
) -> Result<(Arc<dyn Sensor>, Table), TableError> {
    let mut params = spec.params.clone();
    let background = take_background(&mut params)?;
    let built = sensors.build(&spec.model, &params, &())?;
    let mut resolved = built.params;
    let sensor: Arc<dyn Sensor> = Arc::from(built.value);
    match background {
        Some(b) => {
            resolved.insert("background".into(), Value::Float(b));
            Ok((Arc::new(WithBackground::new(sensor, b)?), resolved))
        }
        None => Ok((sensor, resolved)),
    }
}

/// `kind = "model"`: the robot's model with the keys of `[scenario.world.field]` and
/// `[scenario.world.sensor]` changed.
pub(super) fn model_world(
    table: &Table,
    ctx: &WorldContext,
) -> Result<Built<dyn World>, TableError> {
    if let Some(k) = table.keys().find(|k| *k != "field" && *k != "sensor") {
        return Err(TableError::at(
            k,
            "unknown key: a world of kind \"model\" takes a field and a sensor table of keys to change",
        ));
    }
    let field_spec = overlay(&ctx.field, table.get("field"), "field")?;
    let sensor_spec = overlay(&ctx.sensor, table.get("sensor"), "sensor")?;
    if sensor_spec.params.contains_key("temper") {
        return Err(TableError::at(
            "temper",
            "is the estimator's remedy: set it in [scenario.sensor], a world has none",
        )
        .within([Seg::Key("sensor".into())]));
    }
    // Priors on the robot's field (SPEC section 13): the world's values are the truth; a
    // key the world does not set is drawn from the prior in each episode.
    let in_field = |e: TableError| e.within([Seg::Key("field".into())]);
    let robot_priors = FieldPriors::of(&ctx.field.params).map_err(in_field)?;
    if robot_priors.any() {
        return prior_model_world(ctx, robot_priors, field_spec, sensor_spec);
    }
    let field = ctx
        .fields
        .build(&field_spec.model, &field_spec.params, &())
        .map_err(in_field)?;
    let (sensor, sensor_params) = build_sensor(&ctx.sensors, &sensor_spec)
        .map_err(|e| e.within([Seg::Key("sensor".into())]))?;
    let model = ObservationModel::new(ctx.grid, Arc::from(field.value), sensor)
        .map_err(|e| TableError::at("field", e.to_string()))?;
    let field_spec = ModelSpec {
        model: field_spec.model,
        params: field.params,
    };
    Ok(Built {
        value: Box::new(ModelWorld::new(Arc::new(model))),
        params: resolved_model_world(field_spec, sensor_spec.model, sensor_params),
    })
}

/// `kind = "puff"`: [`PuffParams`].
pub(super) fn puff_world(table: &Table, _: &WorldContext) -> Result<Built<dyn World>, TableError> {
    let params: PuffParams = from_table(table)?;
    let world = params.clone().validate()?;
    let params = Table::try_from(&params).map_err(|e| TableError::at("kind", e.to_string()))?;
    Ok(Built {
        value: Box::new(world),
        params,
    })
}

/// `kind = "replay"`'s keys.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ReplayParams {
    /// A NumPy `.npy` file of shape `(T, H, W)`, float32 or float64, relative to the
    /// configuration file.
    path: String,
    /// Seconds per frame.
    frame_time: f64,
    /// A frame's value at a cell above this is a hit there.
    threshold: f64,
    /// The frame every episode starts at (default: drawn from the episode's world stream).
    #[serde(default)]
    start_frame: Option<usize>,
}

/// `kind = "replay"`: a recorded movie, read once and held as one bit per frame and cell.
pub(super) fn replay_world(
    table: &Table,
    ctx: &WorldContext,
) -> Result<Built<dyn World>, TableError> {
    let params: ReplayParams = from_table(table)?;
    let path = ctx.base.join(&params.path);
    let movie = read_movie(&path, params.threshold).map_err(|message| {
        TableError::at(
            "path",
            format!("{} ({}): {message}", params.path, path.display()),
        )
    })?;
    let (w, h) = movie.size();
    if (w, h) != (ctx.grid.width(), ctx.grid.height()) {
        return Err(TableError::at(
            "path",
            format!(
                "{}: a movie of {w} x {h} cells (shape (T, {h}, {w})) does not match the grid, {} x {}",
                params.path,
                ctx.grid.width(),
                ctx.grid.height()
            ),
        ));
    }
    let world = ReplayWorld::new(Arc::new(movie), params.frame_time, params.start_frame)?;
    Ok(Built {
        value: Box::new(world),
        params: table.clone(),
    })
}

/// Reads a `.npy` movie of shape `(T, H, W)`, float32 or float64, C order, thresholded.
///
/// # Errors
/// The file missing or unreadable, not a `.npy` file, of another dtype, order or rank, or
/// truncated, as a message.
pub fn read_movie(path: &Path, threshold: f64) -> Result<Movie, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot be read: {e}"))?;
    decode_movie(&bytes, threshold)
}

/// `text` on one line: its lines trimmed, the empty ones and the caret drawings left out,
/// joined by "; ".
fn one_line(text: &str) -> String {
    text.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.chars().all(|c| matches!(c, '|' | '^' | '-' | '=' | ' ')))
        .collect::<Vec<_>>()
        .join("; ")
}

/// The deepest nesting of brackets a `.npy` header may have.
const MAX_HEADER_DEPTH: usize = 8;

/// Refuses, before npyz reads it, a `.npy` header nested deeper than [`MAX_HEADER_DEPTH`] or
/// whose shape has more values than 64 bits count: npyz 0.9.1 parses deep nesting in time
/// that grows without bound, and multiplies the dimensions unchecked, which panics in a
/// build with overflow checks (and wraps in one without). Whatever else is wrong with the
/// header is npyz's to say.
fn check_header(bytes: &[u8]) -> Result<(), String> {
    let Some(rest) = bytes.strip_prefix(b"\x93NUMPY") else {
        return Ok(());
    };
    let (len, start) = match rest {
        [1, _, a, b, ..] => (usize::from(u16::from_le_bytes([*a, *b])), 10_usize),
        [2 | 3, _, a, b, c, d, ..] => (u32::from_le_bytes([*a, *b, *c, *d]) as usize, 12),
        _ => return Ok(()),
    };
    let Some(header) = bytes.get(start..start.saturating_add(len)) else {
        return Ok(());
    };
    let header = String::from_utf8_lossy(header);
    // npyz's literal parser backtracks without bound on nested brackets (40 deep took over
    // 26 s); a header is a flat dictionary, at most a few levels deep for a structured dtype.
    let mut depth = 0_usize;
    for c in header.chars() {
        match c {
            '(' | '[' | '{' => depth += 1,
            ')' | ']' | '}' => depth = depth.saturating_sub(1),
            _ => {}
        }
        if depth > MAX_HEADER_DEPTH {
            return Err(format!(
                "has a header nested more than {MAX_HEADER_DEPTH} brackets deep: a .npy header is a flat dictionary"
            ));
        }
    }
    let Some(after) = header.find("shape").map(|i| &header[i..]) else {
        return Ok(());
    };
    let (Some(open), Some(close)) = (after.find('('), after.find(')')) else {
        return Ok(());
    };
    if close < open {
        return Ok(());
    }
    let mut product: u64 = 1;
    for token in after[open + 1..close].split(',').map(str::trim) {
        let Some(n) = python_int(token) else {
            if token.is_empty() {
                continue;
            }
            return Ok(());
        };
        product = product.checked_mul(n).ok_or_else(|| {
            format!(
                "has the shape {}: more values than 64 bits count",
                &after[open..=close]
            )
        })?;
    }
    Ok(())
}

/// A Python integer literal (`12`, `1_000`, `0x1f`, `0o17`, `0b101`) as a `u64`.
fn python_int(token: &str) -> Option<u64> {
    let t: String = token.chars().filter(|&c| c != '_').collect();
    let t = t.to_ascii_lowercase();
    let (digits, radix) = match t.get(..2) {
        Some("0x") => (&t[2..], 16),
        Some("0o") => (&t[2..], 8),
        Some("0b") => (&t[2..], 2),
        _ => (t.as_str(), 10),
    };
    u64::from_str_radix(digits, radix).ok()
}

/// The movie held by `bytes`, the contents of a `.npy` file, as [`read_movie`] reads it.
///
/// # Errors
/// As [`read_movie`], but for the file's absence.
pub fn decode_movie(bytes: &[u8], threshold: f64) -> Result<Movie, String> {
    check_header(bytes)?;
    // npyz's header errors draw the header with a caret under the fault over several lines;
    // a configuration error is one line.
    let npy = npyz::NpyFile::new(bytes)
        .map_err(|e| format!("is not a NumPy .npy file: {}", one_line(&e.to_string())))?;
    let shape: Vec<u64> = npy.shape().to_vec();
    let [t, h, w] = shape[..] else {
        return Err(format!(
            "has shape {shape:?}: a movie must have three axes (frames, rows = y, columns = x)"
        ));
    };
    if npy.order() != npyz::Order::C {
        return Err("is in Fortran order: save it in C order (numpy.ascontiguousarray)".into());
    }
    let dims = [t, h, w].map(|d| usize::try_from(d).unwrap_or(usize::MAX));
    let npyz::DType::Plain(ts) = npy.dtype() else {
        return Err(format!(
            "has dtype {:?}: it must be float32 or float64",
            npy.dtype()
        ));
    };
    let truncated = |e: std::io::Error| format!("is truncated or unreadable: {e}");
    let movie = match (ts.type_char(), ts.size_field()) {
        (npyz::TypeChar::Float, 8) => {
            let values = npy.into_vec::<f64>().map_err(truncated)?;
            Movie::new(dims, values, threshold)
        }
        (npyz::TypeChar::Float, 4) => {
            let values = npy.into_vec::<f32>().map_err(truncated)?;
            Movie::new(dims, values.into_iter().map(f64::from), threshold)
        }
        _ => return Err(format!("has dtype {ts}: it must be float32 or float64")),
    };
    movie.map_err(|e| format!("{} {}", e.value, e.expected))
}

/// `frames` (each `H * W` values, row-major from `y = 0`) as the bytes of a float32 `.npy`
/// movie of shape `(T, H, W)`.
///
/// # Errors
/// Only if the encoder fails (it writes to memory).
pub fn encode_movie(grid: Grid, frames: &[Vec<f32>]) -> std::io::Result<Vec<u8>> {
    use npyz::WriterBuilder;
    let shape = [
        frames.len() as u64,
        grid.height() as u64,
        grid.width() as u64,
    ];
    let mut bytes = Vec::new();
    let mut writer = npyz::WriteOptions::new()
        .default_dtype()
        .shape(&shape)
        .writer(&mut bytes)
        .begin_nd()?;
    for frame in frames {
        writer.extend(frame.iter().copied())?;
    }
    writer.finish()?;
    Ok(bytes)
}

/// Registers the three worlds.
pub(super) fn register(worlds: &mut Kinds<dyn World, WorldContext>) {
    worlds.register_table(
        "model",
        "the robot's model with field or sensor keys changed (a mismatch)",
        model_world,
    );
    worlds.register_table(
        "puff",
        "a turbulent plume of puffs in a meandering wind (SPEC section 12)",
        puff_world,
    );
    worlds.register_table(
        "replay",
        "a recorded concentration movie (.npy, frames x rows x columns)",
        replay_world,
    );
    worlds.set_default("model");
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A version-1 `.npy` header with this dictionary text and no data.
    fn header(dict: &str) -> Vec<u8> {
        let mut text = dict.to_owned();
        while (10 + text.len() + 1) % 64 != 0 {
            text.push(' ');
        }
        text.push('\n');
        let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
        bytes.extend_from_slice(&u16::try_from(text.len()).unwrap().to_le_bytes());
        bytes.extend_from_slice(text.as_bytes());
        bytes
    }

    #[test]
    fn a_shape_past_64_bits_is_refused_before_npyz_multiplies_it() {
        let huge = header(
            "{'descr': '<f4', 'fortran_order': False, 'shape': (4294967296, 0x100000000, 2), }",
        );
        let e = decode_movie(&huge, 0.5).unwrap_err();
        assert_eq!(
            e,
            "has the shape (4294967296, 0x100000000, 2): more values than 64 bits count"
        );
        assert!(!e.contains('\n'));
        // Within 64 bits the header goes on to npyz, which finds the data missing.
        let fits = header("{'descr': '<f4', 'fortran_order': False, 'shape': (1_000, 2, 2), }");
        assert!(check_header(&fits).is_ok());
        assert!(decode_movie(&fits, 0.5).is_err());
        assert_eq!(python_int("0b101"), Some(5));
        assert_eq!(python_int("0o17"), Some(15));
        assert_eq!(python_int("-3"), None);
    }

    #[test]
    fn a_deeply_nested_header_is_refused_before_npyz_parses_it() {
        let deep = header(&format!(
            "{{{}'descr': '<f4', 'fortran_order': False, 'shape': (2, 3, 4), }}",
            "[".repeat(40)
        ));
        let e = decode_movie(&deep, 0.5).unwrap_err();
        assert!(e.contains("nested more than 8 brackets deep"), "{e}");
        // A structured dtype's few levels are fine.
        let structured = header(
            "{'descr': [('a', '<f4'), ('b', [('c', '<i4')])], 'fortran_order': False, 'shape': (2,), }",
        );
        assert!(check_header(&structured).is_ok());
    }

    #[test]
    fn npyz_errors_come_out_on_one_line() {
        let bad = header("{'descr': '<f4', 'fortran_order': False, 'shape': (1, 2, 2), } `");
        let e = decode_movie(&bad, 0.5).unwrap_err();
        assert!(e.starts_with("is not a NumPy .npy file: "), "{e}");
        assert!(!e.contains('\n'), "{e}");
    }
}
