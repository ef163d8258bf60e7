//! Worlds apart from the robot's model (SPEC section 12), through the configuration and the
//! binary: mismatch, the puff plume, the replay of a recorded movie, the remedies, and
//! every bad world key refused with its key and line.

use std::path::{Path, PathBuf};
use std::process::Command;

use seek_core::Cell;
use seek_runner::{Experiment, Overrides, Registry, parse_experiment};
use seek_sim::{EpisodeResult, EpisodeSeeds, run_episode};

fn seek() -> Command {
    Command::new(env!("CARGO_BIN_EXE_seek"))
}

/// The Table I geometry with wind on a smaller grid, with `extra` appended (a world table).
fn config(extra: &str) -> String {
    format!(
        r#"name = "worlds"
episodes = 6
seed = 7

[scenario]
grid = [41, 41]
source = [20, 4]
start = [34, 38]
max_time = 3000.0

[scenario.field]
wind = [0.0, 1.0]
lifetime = 500.0

[policies.er]
kind = "expected-rate"

{extra}
"#
    )
}

fn parse(text: &str, origin: &str) -> seek_runner::Result<Experiment> {
    parse_experiment(text, origin, Overrides::default(), &Registry::standard())
}

fn episodes(experiment: &Experiment, variant: usize, n: u64) -> Vec<EpisodeResult> {
    let v = &experiment.variants[variant];
    let policy = v.policies[0].policy.as_ref();
    (0..n)
        .map(|i| {
            let seeds = EpisodeSeeds::derive(experiment.seed, &v.label, &v.policies[0].name, i);
            let mut r = run_episode(&v.scenario, policy, seeds).unwrap();
            r.wall_us = 0;
            r
        })
        .collect()
}

#[test]
fn a_model_world_without_changes_is_the_model_to_the_bit_and_a_mismatch_is_not() {
    let plain = parse(&config(""), "plain.toml").unwrap();
    let same = parse(&config("[scenario.world]\nkind = \"model\"\n"), "same.toml").unwrap();
    assert_eq!(episodes(&plain, 0, 6), episodes(&same, 0, 6));
    // The world's own diffusivity written out is still the model; four times it is not.
    let world = |d: f64| {
        parse(
            &config(&format!(
                "[scenario.world]\nkind = \"model\"\n[scenario.world.field]\ndiffusivity = {d:?}\n"
            )),
            "world.toml",
        )
        .unwrap()
    };
    assert_eq!(episodes(&plain, 0, 6), episodes(&world(1.0), 0, 6));
    let wrong = episodes(&world(4.0), 0, 6);
    let exact = episodes(&plain, 0, 6);
    assert_eq!(
        wrong
            .iter()
            .map(|r| (r.start, r.source))
            .collect::<Vec<_>>(),
        exact
            .iter()
            .map(|r| (r.start, r.source))
            .collect::<Vec<_>>(),
        "the same placements"
    );
    assert_ne!(wrong, exact);
    // Swept like any key: each value its own scenario.
    let swept = parse(
        &config("[sweep]\n\"scenario.world.field.diffusivity\" = [1.0, 4.0]\n"),
        "swept.toml",
    )
    .unwrap();
    assert_eq!(swept.variants.len(), 2);
    // The resolved configuration records the world with every key.
    let resolved = swept.resolved();
    let world = &resolved["variants"][1]["scenario"]["world"];
    assert_eq!(world["kind"], "model");
    assert_eq!(world["field"]["diffusivity"], 4.0);
    assert_eq!(world["field"]["lifetime"], 500.0);
    assert!(
        resolved["variants"][0]["scenario"]
            .get("background")
            .is_none()
    );
}

#[test]
fn no_world_table_leaves_the_resolved_configuration_as_it_was() {
    let plain = parse(&config(""), "plain.toml").unwrap();
    let resolved = plain.resolved();
    let scenario = &resolved["variants"][0]["scenario"];
    assert!(scenario.get("world").is_none(), "{scenario}");
    assert!(scenario["sensor"].get("background").is_none());
    assert!(scenario["sensor"].get("temper").is_none());
}

/// Every bad world key is refused with the TOML path and its line, before any episode.
#[test]
fn bad_world_keys_name_the_key_and_the_line() {
    let cases: &[(&str, &str, &str)] = &[
        (
            "[scenario.world]\nkind = \"puff\"\npuff_rate = -1.0\n",
            "scenario.world.puff_rate",
            "must be a finite number > 0",
        ),
        (
            "[scenario.world]\nkind = \"puff\"\nmeander = nan\n",
            "scenario.world.meander",
            "NaN",
        ),
        (
            "[scenario.world]\nkind = \"puff\"\npuff_lifetime = 0.0\n",
            "scenario.world.puff_lifetime",
            "> 0",
        ),
        (
            "[scenario.world]\nkind = \"puff\"\nsubstep = -0.5\n",
            "scenario.world.substep",
            "> 0",
        ),
        (
            "[scenario.world]\nkind = \"puff\"\nwind = [0.0, inf]\n",
            "scenario.world.wind",
            "finite",
        ),
        (
            "[scenario.world]\nkind = \"puff\"\npuff_rat = 1.0\n",
            "scenario.world.puff_rat",
            "unknown field",
        ),
        (
            "[scenario.world]\nkind = \"fog\"\n",
            "scenario.world.kind",
            "puff",
        ),
        (
            "[scenario.world]\nkind = \"model\"\n[scenario.world.field]\ndiffusivity = -2.0\n",
            "scenario.world.field.diffusivity",
            "must be > 0",
        ),
        (
            "[scenario.world]\nkind = \"model\"\n[scenario.world.sensor]\ntemper = 0.5\n",
            "scenario.world.sensor.temper",
            "estimator",
        ),
        (
            "[scenario.world]\nkind = \"replay\"\npath = \"missing.npy\"\nframe_time = 1.0\nthreshold = 0.5\n",
            "scenario.world.path",
            "cannot be read",
        ),
        (
            "[scenario.world]\nkind = \"replay\"\npath = \"missing.npy\"\nthreshold = 0.5\n",
            "scenario.world.frame_time",
            "missing",
        ),
        (
            "[scenario.sensor]\ntemper = 1.5\n",
            "scenario.sensor.temper",
            "(0, 1]",
        ),
        (
            "[scenario.sensor]\nbackground = -0.1\n",
            "scenario.sensor.background",
            ">= 0",
        ),
    ];
    for (extra, key, expected) in cases {
        let text = config(extra);
        let e = parse(&text, "bad.toml").unwrap_err().to_string();
        let lines: Vec<&str> = text.lines().collect();
        let line = lines
            .iter()
            .rposition(|l| {
                let k = key.rsplit('.').next().unwrap();
                l.starts_with(&format!("{k} =")) || l.starts_with(&format!("{k}=="))
            })
            .map(|i| i + 1);
        assert!(e.contains(key), "{extra}: {e}");
        assert!(e.contains(expected), "{extra}: {e}");
        if let Some(line) = line {
            assert!(e.contains(&format!("bad.toml:{line}")), "{extra}: {e}");
        }
    }
}

/// A world that cannot serve the scenario is refused before the first episode.
#[test]
fn a_world_the_scenario_cannot_take_is_refused() {
    let text = config("[scenario.world]\nkind = \"puff\"\n").replace(
        "source = [20, 4]",
        "source = \"posterior\"\nstart = \"center\"",
    );
    let text = text.replace("start = [34, 38]\n", "");
    let e = parse(&text, "p.toml").unwrap_err().to_string();
    assert!(
        e.contains("scenario.source") && e.contains("place it"),
        "{e}"
    );
    let text = config("[scenario.world]\nkind = \"puff\"\n").replace(
        "max_time = 3000.0",
        "max_time = 3000.0\ninitial_measurement = \"positive\"",
    );
    let e = parse(&text, "p.toml").unwrap_err().to_string();
    assert!(e.contains("scenario.initial_measurement"), "{e}");
}

fn write_config(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// `seek world` records the puff world; a replay of that movie, a frame per substep and a
/// threshold below one puff, detects a hit in every window the puff world does and in no
/// other (the puff world counts distinct puffs, the replay frames: the counts may differ,
/// whether there is a hit may not).
#[test]
fn a_replay_of_a_recorded_puff_world_detects_what_the_puff_world_detects() {
    let dir = tempfile::tempdir().unwrap();
    let puff = "[scenario.world]\nkind = \"puff\"\nwind = [0.0, 0.8]\nmeander = 0.4\nmeander_time = 20.0\npuff_lifetime = 80.0\npuff_radius = 1.5\n";
    let puff_config = write_config(dir.path(), "puff.toml", &config(puff));
    let movie = dir.path().join("movies/puff.npy");
    let out = seek()
        .arg("world")
        .arg(&puff_config)
        .args(["--frames", "800", "--frame-time", "1"])
        .arg("--out")
        .arg(&movie)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let replay = "[scenario.world]\nkind = \"replay\"\npath = \"movies/puff.npy\"\nframe_time = 1.0\nthreshold = 0.5\nstart_frame = 0\n";
    let replay_config = write_config(dir.path(), "replay.toml", &config(replay));
    let load = |p: &Path| {
        seek_runner::load_experiment(p, Overrides::default(), &Registry::standard()).unwrap()
    };
    let (a, b) = (load(&puff_config), load(&replay_config));
    let seeds = EpisodeSeeds::derive(a.seed, &a.variants[0].label, "world", 0);
    let source = Cell::new(20, 4);
    let mut puffs = a.variants[0]
        .scenario
        .world()
        .begin(source, seeds.world_run_rng());
    let mut frames = b.variants[0]
        .scenario
        .world()
        .begin(source, seeds.world_run_rng());
    let mut noise = seeds.world_run_rng();
    let (mut hits, mut windows) = (0, 0);
    for w in 0..110 {
        // Windows of 5 s after pauses of 1 to 4 s (the robot moving), over cells near the
        // plume.
        let from = f64::from(w) * 7.0 - f64::from(w % 3);
        let cell = Cell::new(18 + (w as usize % 5), 8 + (w as usize % 23));
        let z = puffs.measure(cell, from, 5.0, &mut noise);
        let y = frames.measure(cell, from, 5.0, &mut noise);
        assert_eq!(
            z > 0,
            y > 0,
            "window {w} at {cell:?} from {from} s: {z} puffs, {y} frames"
        );
        assert!(y <= 5, "at most one frame per second of the window");
        hits += usize::from(z > 0);
        windows += 1;
    }
    assert!(
        hits > 10 && hits < windows,
        "the comparison must see hits and misses: {hits} of {windows}"
    );
}

/// Bad movies: missing, not a `.npy`, of the wrong dtype, rank or size, truncated, a shape
/// far beyond the data, a NaN; each is an error naming `scenario.world.path`, and `seek run`
/// exits non-zero writing nothing.
#[test]
fn bad_movies_are_refused_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let npy = |dtype: &str, shape: &str, data: &[u8]| {
        let header = format!("{{'descr': '{dtype}', 'fortran_order': False, 'shape': {shape}, }}");
        let mut h = header.into_bytes();
        while (10 + h.len() + 1) % 64 != 0 {
            h.push(b' ');
        }
        h.push(b'\n');
        let mut out = b"\x93NUMPY\x01\x00".to_vec();
        out.extend_from_slice(&u16::try_from(h.len()).unwrap().to_le_bytes());
        out.extend_from_slice(&h);
        out.extend_from_slice(data);
        out
    };
    let cells = 41 * 41;
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "text.npy",
            b"frames, one per line\n".to_vec(),
            "not a NumPy .npy file",
        ),
        (
            "ints.npy",
            npy("<i4", "(1, 41, 41)", &vec![0u8; 4 * cells]),
            "float32 or float64",
        ),
        (
            "flat.npy",
            npy("<f4", "(1681,)", &vec![0u8; 4 * cells]),
            "three axes",
        ),
        (
            "small.npy",
            npy("<f4", "(2, 40, 41)", &vec![0u8; 8 * 40 * 41]),
            "does not match the grid",
        ),
        (
            "short.npy",
            npy("<f8", "(3, 41, 41)", &vec![0u8; 8 * cells]),
            "truncated",
        ),
        (
            // 2^48 values claimed, four given: refused without allocating for the shape.
            "huge.npy",
            npy("<f4", "(65536, 65536, 65536)", &[0u8; 16]),
            "truncated",
        ),
        (
            "nan.npy",
            npy(
                "<f4",
                "(1, 41, 41)",
                &[0.0f32; 40]
                    .into_iter()
                    .chain([f32::NAN])
                    .chain(std::iter::repeat_n(0.0, cells - 41))
                    .flat_map(f32::to_le_bytes)
                    .collect::<Vec<u8>>(),
            ),
            "NaN at frame 0",
        ),
    ];
    for (name, bytes, expected) in cases {
        std::fs::write(dir.path().join(name), bytes).unwrap();
        let text = config(&format!(
            "[scenario.world]\nkind = \"replay\"\npath = \"{name}\"\nframe_time = 1.0\nthreshold = 0.5\n"
        ));
        let path = write_config(dir.path(), "bad.toml", &text);
        let out_dir = dir.path().join("out");
        let out = seek()
            .arg("run")
            .arg(&path)
            .arg("--out")
            .arg(&out_dir)
            .arg("--quiet")
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{name}");
        assert!(stderr.contains("scenario.world.path"), "{name}: {stderr}");
        assert!(stderr.contains(expected), "{name}: {stderr}");
        assert!(!out_dir.exists(), "{name}: nothing is written");
    }
}

/// A hit the model thinks impossible: the robot's model has the wind the other way, so the
/// source's plume never reaches the start, and the first measurement there is a hit. Without
/// a remedy the true cell is all but ruled out; with `background` or `temper` it keeps a
/// share of the belief that later measurements can restore.
#[test]
fn remedies_keep_the_true_source_alive_after_an_impossible_hit() {
    use seek_bayes::{ObservationModel, Posterior};
    use seek_field::{PlumeParams, PoissonSensor, WithBackground};
    use std::sync::Arc;
    let grid = seek_core::Grid::new(41, 41).unwrap();
    let field = Arc::new(
        PlumeParams {
            wind: [0.0, -1.0],
            lifetime: 500.0,
            ..PlumeParams::default()
        }
        .validate()
        .unwrap(),
    );
    let sensor: Arc<dyn seek_field::Sensor> = Arc::new(PoissonSensor::new(5.0).unwrap());
    let source = Cell::new(20, 4);
    let at = Cell::new(20, 30);
    let share = |model: &ObservationModel, temper: f64| {
        let mut p = Posterior::uniform_except(grid, &[at]).unwrap();
        for _ in 0..3 {
            p.update_tempered(model, at, 2, temper).unwrap();
        }
        p.prob(source) * grid.len() as f64
    };
    let plain = ObservationModel::new(grid, field.clone(), sensor.clone()).unwrap();
    let background = ObservationModel::new(
        grid,
        field.clone(),
        Arc::new(WithBackground::new(sensor, 0.05).unwrap()),
    )
    .unwrap();
    let bare = share(&plain, 1.0);
    let tempered = share(&plain, 0.2);
    let with_background = share(&background, 1.0);
    // Relative to a uniform belief (1.0): the bare update all but zeroes the true cell.
    assert!(bare < 1e-6, "no remedy: {bare}");
    assert!(with_background > 1e-2, "background: {with_background}");
    assert!(tempered > 1e3 * bare, "temper: {tempered} vs {bare}");
}
