//! Perseus's solution files (`solution = "path"`): a read solve is the solved one to the
//! bit, a solve of fewer stages or rounds goes on to the bits of one solve of them all, a
//! file of other parameters or another scenario is refused by name, and a solve that
//! cannot be written is not lost.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use base64::Engine;
use base64::engine::general_purpose::STANDARD as BASE64;
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use seek_baselines::{
    FirstMeasurement, PerseusBackup, PerseusDecision, PerseusFrame, PerseusParams,
};
use seek_bayes::{ObservationModel, Posterior};
use seek_core::{Cell, Connectivity, Motion, VisitCounts};
use seek_field::{PlumeParams, TruncatedSensor};
use seek_policy::{Policy, SearchState};

const MOTION: Motion = Motion::new(Connectivity::Four, false);

fn model(side: usize, categories: u32, release_rate: f64) -> ObservationModel {
    let grid = seek_core::Grid::new(side, side).unwrap();
    ObservationModel::new(
        grid,
        Arc::new(
            PlumeParams::isotropic(release_rate, 1.0, 1.0)
                .validate()
                .unwrap(),
        ),
        Arc::new(TruncatedSensor::new(1.0, categories).unwrap()),
    )
    .unwrap()
}

/// The parameters of a frame, with a solution file or none.
type Params = fn(Option<&Path>) -> PerseusParams;

fn cell_frame(solution: Option<&Path>) -> PerseusParams {
    PerseusParams {
        episodes: 30,
        rounds: 1,
        stages: 40,
        exploration: 0.3,
        first_measurement: FirstMeasurement::Positive,
        solution: solution.map(Path::to_path_buf),
        ..PerseusParams::default()
    }
}

fn offset_frame(solution: Option<&Path>) -> PerseusParams {
    PerseusParams {
        frame: PerseusFrame::Offset,
        backup: PerseusBackup::Cell,
        decision: PerseusDecision::Cell,
        ..cell_frame(solution)
    }
}

/// The offset frame following its best plan over the set closed under its plans'
/// continuations.
fn continued(solution: Option<&Path>) -> PerseusParams {
    PerseusParams {
        decision: PerseusDecision::Plan,
        continuations: true,
        ..offset_frame(solution)
    }
}

/// What a policy does on the 5 x 5 search: the solve's figures (as bits), and the decisions
/// and their values (as bits) along a search in which every measurement after the first
/// hit is a miss.
#[derive(Debug, PartialEq)]
struct Behaviour {
    figures: Vec<u64>,
    alphas: usize,
    steps: Vec<Cell>,
    values: Vec<Option<u64>>,
}

fn behaviour(
    params: &PerseusParams,
    m: &ObservationModel,
    start: Cell,
) -> Result<Behaviour, String> {
    let policy = params.clone().validate().map_err(|e| e.to_string())?;
    let mut visits = VisitCounts::new(m.grid());
    let mut at = start;
    let mut pi = Posterior::uniform_except(m.grid(), &[at]).unwrap();
    pi.update(m, at, 1).unwrap();
    let mut rng = Pcg64Mcg::seed_from_u64(3);
    let mut figures = Vec::new();
    let mut alphas = 0;
    let mut steps = Vec::new();
    let mut values = Vec::new();
    for k in 0..8 {
        let state = SearchState::new(m, MOTION, &pi, at, &visits)
            .unwrap()
            .with_steps_taken(k);
        let plan = policy.plan(&state, &mut rng).map_err(|e| e.to_string())?;
        let next = plan.steps[0];
        values.push(plan.info.objective.map(f64::to_bits));
        if k == 0 {
            let s = policy.solution(&state).map_err(|e| e.to_string())?;
            figures = vec![
                s.start_value.to_bits(),
                s.value(&state).to_bits(),
                s.belief_points as u64,
                s.stages as u64,
            ];
            figures.extend(s.stage_values.iter().map(|v| v.to_bits()));
            alphas = s.alpha_count();
        }
        steps.push(next);
        visits.visit(next);
        pi.observe_absence(next, 1.0).unwrap();
        pi.update(m, next, 0).unwrap();
        at = next;
    }
    Ok(Behaviour {
        figures,
        alphas,
        steps,
        values,
    })
}

fn folder(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("seek-perseus-file-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn a_read_solution_is_the_solved_one_to_the_bit() {
    let m = model(5, 3, 1.0);
    let start = m.grid().center();
    let dir = folder("bits");
    let frames: [(&str, Params); 3] = [
        ("cell", cell_frame),
        ("offset", offset_frame),
        ("continuations", continued),
    ];
    for (frame, params) in frames {
        let path = dir.join(format!("{frame}.json"));
        let solved = behaviour(&params(None), &m, start).unwrap();
        // Without the file: solved, and written.
        assert_eq!(
            behaviour(&params(Some(&path)), &m, start).unwrap(),
            solved,
            "{frame}"
        );
        let written = std::fs::read(&path).unwrap();
        // With it: read, the same figures and decisions.
        assert_eq!(
            behaviour(&params(Some(&path)), &m, start).unwrap(),
            solved,
            "{frame}"
        );
        // The same solve writes the same bytes.
        std::fs::remove_file(&path).unwrap();
        behaviour(&params(Some(&path)), &m, start).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), written, "{frame}");
        // The companion: a file whose figure was changed gives the changed figure, so the
        // policy read it rather than solving again.
        let mut json: serde_json::Value = serde_json::from_slice(&written).unwrap();
        json["start_value"] = "1234.5".into();
        std::fs::write(&path, json.to_string()).unwrap();
        let read = behaviour(&params(Some(&path)), &m, start).unwrap();
        assert_eq!(f64::from_bits(read.figures[0]), 1234.5, "{frame}");
        assert_ne!(read, solved, "{frame}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_file_of_other_parameters_or_another_scenario_is_refused_by_name() {
    let m = model(5, 3, 1.0);
    let start = m.grid().center();
    let dir = folder("refused");
    let path = dir.join("s.json");
    behaviour(&offset_frame(Some(&path)), &m, start).unwrap();
    let refusal = |params: PerseusParams, m: &ObservationModel, start: Cell| {
        let file = params.solution.clone().unwrap();
        let err = behaviour(&params, m, start).unwrap_err();
        assert!(
            err.contains("solution = ") && err.contains(&*file.to_string_lossy()),
            "names neither the key nor the file: {err}"
        );
        err
    };
    let err = refusal(
        PerseusParams {
            stages: 39,
            ..offset_frame(Some(&path))
        },
        &m,
        start,
    );
    assert!(
        err.contains("stages = 40") && err.contains("stages = 39"),
        "{err}"
    );
    let err = refusal(cell_frame(Some(&path)), &m, start);
    assert!(
        err.contains("frame = \"offset\"") && err.contains("frame = \"cell\""),
        "{err}"
    );
    // `decision` shapes a solve only from a second round on: one round's file serves
    // either rule, a two-round file only its own.
    behaviour(
        &PerseusParams {
            decision: PerseusDecision::Full,
            ..offset_frame(Some(&path))
        },
        &m,
        start,
    )
    .unwrap();
    let two = dir.join("two.json");
    let two_rounds = |decision| PerseusParams {
        rounds: 2,
        decision,
        episodes: 10,
        ..offset_frame(Some(&two))
    };
    behaviour(&two_rounds(PerseusDecision::Cell), &m, start).unwrap();
    let err = refusal(
        PerseusParams {
            solution: Some(path.with_file_name("two.json")),
            ..two_rounds(PerseusDecision::Full)
        },
        &m,
        start,
    );
    assert!(err.contains("decision = \"cell\""), "{err}");
    // Another start, sensor or field.
    let err = refusal(offset_frame(Some(&path)), &m, Cell::new(0, 0));
    assert!(err.contains("start [2, 2], this one's [0, 0]"), "{err}");
    let err = refusal(offset_frame(Some(&path)), &model(5, 2, 1.0), start);
    assert!(err.contains("outcomes 3, this one's 2"), "{err}");
    let err = refusal(offset_frame(Some(&path)), &model(5, 3, 2.0), start);
    assert!(err.contains("likelihood"), "{err}");
    // Not a solution file at all, or of another version.
    std::fs::write(&path, "{\"format\": 1}").unwrap();
    let err = refusal(offset_frame(Some(&path)), &m, start);
    assert!(err.contains("not a Perseus solution file"), "{err}");
    let mut json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&two).unwrap()).unwrap();
    json["version"] = 9.into();
    std::fs::write(&path, json.to_string()).unwrap();
    let err = refusal(
        PerseusParams {
            solution: Some(path.clone()),
            ..two_rounds(PerseusDecision::Cell)
        },
        &m,
        start,
    );
    assert!(
        err.contains("version 9") && err.contains("version 2"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_plans_behind_a_set_are_kept_checked_and_asked_for_by_name() {
    let m = model(5, 3, 1.0);
    let start = m.grid().center();
    let dir = folder("plans");
    let with = dir.join("with.json");
    let without = dir.join("without.json");
    let plain = |solution: Option<&Path>| PerseusParams {
        continuations: false,
        ..continued(solution)
    };
    // The same solve; the closed set holds the set, so along the same steps no best
    // plan's value is above the set's; and a file with the plans serves a policy without
    // them as its own solve.
    let closed = behaviour(&continued(Some(&with)), &m, start).unwrap();
    let alone = behaviour(&plain(None), &m, start).unwrap();
    assert_eq!(closed.figures, alone.figures, "the solve itself");
    let value = |v: &Option<u64>| f64::from_bits(v.unwrap());
    for (k, (c, a)) in closed.values.iter().zip(&alone.values).enumerate() {
        if closed.steps[..=k] == alone.steps[..=k] {
            assert!(
                value(c) <= value(a),
                "decision {k}: {} > {}",
                value(c),
                value(a)
            );
        }
    }
    assert_eq!(behaviour(&plain(Some(&with)), &m, start).unwrap(), alone);
    // A file without them is refused by the key that asks for them.
    behaviour(&plain(Some(&without)), &m, start).unwrap();
    let err = behaviour(&continued(Some(&without)), &m, start).unwrap_err();
    assert!(
        err.contains("solution = ") && err.contains("continuations = true"),
        "{err}"
    );
    // Plans that do not give the set's alphas back are refused, not followed.
    let mut json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&with).unwrap()).unwrap();
    let steps = json["sets"]["offset"]["plans"]["steps"].as_str().unwrap();
    let mut bytes = BASE64.decode(steps).unwrap();
    let last = bytes.len() - 2;
    bytes[last] = if bytes[last] == 0 { 1 } else { 0 };
    bytes[last + 1] = if bytes[last] == 0 { 1 } else { 0 };
    json["sets"]["offset"]["plans"]["steps"] = BASE64.encode(&bytes).into();
    std::fs::write(&with, json.to_string()).unwrap();
    let err = behaviour(&continued(Some(&with)), &m, start).unwrap_err();
    assert!(err.contains("do not give its alphas back"), "{err}");
    // Outside the offset frame, or with decisions that search the points' alphas only.
    for (params, why) in [
        (
            PerseusParams {
                frame: PerseusFrame::Cell,
                backup: PerseusBackup::Full,
                ..continued(None)
            },
            "frame",
        ),
        (
            PerseusParams {
                decision: PerseusDecision::Cell,
                ..continued(None)
            },
            "decision",
        ),
    ] {
        let err = params.validate().unwrap_err().to_string();
        assert!(err.contains("continuations") && err.contains(why), "{err}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_path_with_nowhere_to_write_is_refused_and_a_failed_write_loses_nothing() {
    let dir = folder("paths");
    for (path, says) in [
        (dir.clone(), "must name a file"),
        (dir.join("missing").join("s.json"), "folder does not exist"),
    ] {
        let err = cell_frame(Some(&path)).validate().unwrap_err().to_string();
        assert!(err.contains("solution") && err.contains(says), "{err}");
    }
    // The folder goes after the check: the solve is kept and used all the same.
    let m = model(5, 3, 1.0);
    let start = m.grid().center();
    let sub = dir.join("gone");
    std::fs::create_dir(&sub).unwrap();
    let policy = offset_frame(Some(&sub.join("s.json"))).validate().unwrap();
    std::fs::remove_dir(&sub).unwrap();
    let visits = VisitCounts::new(m.grid());
    let mut pi = Posterior::uniform_except(m.grid(), &[start]).unwrap();
    pi.update(&m, start, 1).unwrap();
    let state = SearchState::new(&m, MOTION, &pi, start, &visits).unwrap();
    let step = policy
        .plan(&state, &mut Pcg64Mcg::seed_from_u64(3))
        .unwrap()
        .steps[0];
    assert!(!sub.exists());
    assert_eq!(
        vec![step],
        behaviour(&offset_frame(None), &m, start).unwrap().steps[..1]
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

fn with_stages(stages: usize, params: PerseusParams) -> PerseusParams {
    PerseusParams { stages, ..params }
}

#[test]
fn a_solve_of_fewer_stages_goes_on_to_the_bits_of_one_solve_of_them_all() {
    let m = model(5, 3, 1.0);
    let start = m.grid().center();
    let dir = folder("more");
    let full_backup = |solution: Option<&Path>| PerseusParams {
        backup: PerseusBackup::Full,
        decision: PerseusDecision::Full,
        ..offset_frame(solution)
    };
    let frames: [(&str, Params); 3] = [
        ("cell", cell_frame),
        ("offset", offset_frame),
        ("offset, full backup", full_backup),
    ];
    for (frame, params) in frames {
        let (short, long) = (6, 14);
        let path = dir.join("going-on.json");
        let solved = behaviour(&with_stages(long, params(None)), &m, start).unwrap();
        // Every stage of the long solve ran, so the short one stopped before converging.
        assert_eq!(solved.figures[3], long as u64, "{frame}");
        behaviour(&with_stages(short, params(Some(&path))), &m, start).unwrap();
        let went_on = behaviour(&with_stages(long, params(Some(&path))), &m, start).unwrap();
        assert_eq!(went_on, solved, "{frame}");
        // The file now holds the long solve, byte for byte as one written by it.
        let after = std::fs::read(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        behaviour(&with_stages(long, params(Some(&path))), &m, start).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), after, "{frame}");
        std::fs::remove_file(&path).unwrap();
    }
    // A file whose progress is not its set's (every point's best naming the first alpha)
    // is refused, not gone on from: a stage would never end on it.
    let path = dir.join("edited.json");
    behaviour(&with_stages(6, offset_frame(Some(&path))), &m, start).unwrap();
    let mut json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    let progress = &mut json["sets"]["offset"]["progress"];
    let best = BASE64.decode(progress["best"].as_str().unwrap()).unwrap();
    assert!(best.iter().any(|&b| b != 0));
    progress["best"] = BASE64.encode(vec![0; best.len()]).into();
    std::fs::write(&path, json.to_string()).unwrap();
    let err = behaviour(&with_stages(14, offset_frame(Some(&path))), &m, start).unwrap_err();
    assert!(
        err.contains("the solve of 6 stages to go on from: its progress is not its set's"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_solve_of_one_round_goes_on_to_more_rounds_to_the_bits_of_one_solve_of_them_all() {
    let m = model(5, 3, 1.0);
    let start = m.grid().center();
    let dir = folder("rounds");
    let plan = |solution: Option<&Path>| PerseusParams {
        decision: PerseusDecision::Plan,
        ..offset_frame(solution)
    };
    let frames: [(&str, Params); 3] = [
        ("cell", cell_frame),
        ("offset", offset_frame),
        ("offset, plan decisions", plan),
    ];
    let rounds = |rounds, stages, params: PerseusParams| PerseusParams {
        rounds,
        episodes: 10,
        ..with_stages(stages, params)
    };
    // The first round's stages: as many as the policy's, fewer, and so many that they
    // converge (the later round then starts from where they stopped).
    for (first, stages) in [(8, 8), (5, 8), (5000, 5000)] {
        for (frame, params) in frames {
            let case = format!("{frame}, {first} stages, then 2 rounds of {stages}");
            let path = dir.join("rounds.json");
            let solved = behaviour(&rounds(2, stages, params(None)), &m, start).unwrap();
            let one = behaviour(&rounds(1, first, params(Some(&path))), &m, start).unwrap();
            if first == 5000 {
                assert!(one.figures[3] < 5000, "{case}: {:?}", one.figures);
            }
            // The second round added stages and points to the first's.
            assert!(solved.figures[3] > one.figures[3], "{case}");
            assert!(solved.figures[2] > one.figures[2], "{case}");
            let went_on = behaviour(&rounds(2, stages, params(Some(&path))), &m, start).unwrap();
            assert_eq!(went_on, solved, "{case}");
            // The file now holds the solve of two rounds, byte for byte as one written by it.
            let after = std::fs::read(&path).unwrap();
            std::fs::remove_file(&path).unwrap();
            behaviour(&rounds(2, stages, params(Some(&path))), &m, start).unwrap();
            assert_eq!(std::fs::read(&path).unwrap(), after, "{case}");
            std::fs::remove_file(&path).unwrap();
        }
    }
    // Refused: a file of two rounds for a third, and one round of more stages than asked.
    let path = dir.join("two.json");
    behaviour(&rounds(2, 6, offset_frame(Some(&path))), &m, start).unwrap();
    let err = behaviour(&rounds(3, 6, offset_frame(Some(&path))), &m, start).unwrap_err();
    assert!(
        err.contains("rounds = 2, this policy has rounds = 3; only a solve of one round goes on to more stages or rounds"),
        "{err}"
    );
    let path = dir.join("one.json");
    behaviour(&rounds(1, 9, offset_frame(Some(&path))), &m, start).unwrap();
    let err = behaviour(&rounds(2, 6, offset_frame(Some(&path))), &m, start).unwrap_err();
    assert!(
        err.contains("was solved with stages = 9, this policy has stages = 6 ("),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_converged_solve_serves_more_stages_and_an_older_file_or_two_rounds_are_refused() {
    let m = model(5, 3, 1.0);
    let start = m.grid().center();
    let dir = folder("converged");
    // A solve that converges before its stages: more stages read it as it stands (its
    // edited figure shows that nothing was solved).
    let path = dir.join("converged.json");
    let converged = behaviour(&with_stages(5000, offset_frame(Some(&path))), &m, start).unwrap();
    assert!(converged.figures[3] < 5000, "{:?}", converged.figures);
    let mut json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    assert_eq!(json["converged"], true);
    json["start_value"] = "1234.5".into();
    std::fs::write(&path, json.to_string()).unwrap();
    let read = behaviour(&with_stages(9000, offset_frame(Some(&path))), &m, start).unwrap();
    assert_eq!(f64::from_bits(read.figures[0]), 1234.5);
    // A file of the first version (no progress kept): read for its own stages, refused for
    // more.
    let path = dir.join("first-version.json");
    behaviour(&with_stages(6, offset_frame(Some(&path))), &m, start).unwrap();
    let mut json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    json["version"] = 1.into();
    let fields = json.as_object_mut().unwrap();
    fields.remove("converged");
    fields.remove("points_hash");
    json["sets"]["offset"]
        .as_object_mut()
        .unwrap()
        .remove("progress");
    std::fs::write(&path, json.to_string()).unwrap();
    assert_eq!(
        behaviour(&with_stages(6, offset_frame(Some(&path))), &m, start).unwrap(),
        behaviour(&with_stages(6, offset_frame(None)), &m, start).unwrap()
    );
    let err = behaviour(&with_stages(7, offset_frame(Some(&path))), &m, start).unwrap_err();
    assert!(
        err.contains("stages = 6 by an older version") && err.contains("stages = 7"),
        "{err}"
    );
    let more_rounds = PerseusParams {
        rounds: 2,
        ..with_stages(6, offset_frame(Some(&path)))
    };
    let err = behaviour(&more_rounds, &m, start).unwrap_err();
    assert!(
        err.contains("rounds = 1, stages = 6 by an older version")
            && err.contains("this policy's rounds = 2, stages = 6"),
        "{err}"
    );
    // Two rounds: the first round's stages shape the second's points.
    let two = |stages, path: &Path| PerseusParams {
        rounds: 2,
        episodes: 10,
        ..with_stages(stages, offset_frame(Some(path)))
    };
    let path = dir.join("two.json");
    behaviour(&two(6, &path), &m, start).unwrap();
    let err = behaviour(&two(7, &path), &m, start).unwrap_err();
    assert!(
        err.contains("stages = 6, this policy has stages = 7; only a solve of one round"),
        "{err}"
    );
    // Fewer stages than the file's: refused as before.
    let err = behaviour(&two(5, &path), &m, start).unwrap_err();
    assert!(
        err.contains("stages = 6, this policy has stages = 5 ("),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
