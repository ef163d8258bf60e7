//! `seek animate` and `seek view` end to end: a traced episode as a GIF and as an HTML
//! viewer, a trace of the first format, and bad traces and outputs.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn seek() -> Command {
    Command::new(env!("CARGO_BIN_EXE_seek"))
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn ok(cmd: &mut Command) -> Output {
    let out = cmd.output().expect("seek runs");
    assert!(
        out.status.success(),
        "{cmd:?} failed: {}\n{}",
        String::from_utf8_lossy(&out.stderr),
        String::from_utf8_lossy(&out.stdout)
    );
    out
}

/// Runs a command that must fail with one line on stderr; returns it.
fn fails(cmd: &mut Command) -> String {
    let out = cmd.output().expect("seek runs");
    assert!(!out.status.success(), "{cmd:?} should fail");
    assert_eq!(out.status.code(), Some(1), "{cmd:?}: exit status 1");
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(stderr.trim_end().lines().count(), 1, "one line: {stderr}");
    stderr
}

/// Traces episode 0 of BLMPC in the tiny configuration's wind scenario into `file`.
fn trace(file: &Path, extra: &[&str]) {
    ok(seek()
        .arg("trace")
        .arg(repo().join("configs/tiny.toml"))
        .args(["--policy", "blmpc", "--episode", "0", "--scenario", "wind"])
        .args(extra)
        .arg("--out")
        .arg(file));
}

/// The pictures of a GIF as a viewer composes them (palette indices).
fn gif_pictures(bytes: &[u8]) -> Vec<Vec<u8>> {
    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::Indexed);
    let mut decoder = options.read_info(bytes).unwrap();
    let (w, h) = (usize::from(decoder.width()), usize::from(decoder.height()));
    let mut canvas = vec![0u8; w * h];
    let mut pictures = Vec::new();
    while let Some(f) = decoder.read_next_frame().unwrap() {
        let fw = usize::from(f.width);
        for (i, &v) in f.buffer.iter().enumerate() {
            if Some(v) != f.transparent {
                canvas[(i / fw + usize::from(f.top)) * w + i % fw + usize::from(f.left)] = v;
            }
        }
        pictures.push(canvas.clone());
    }
    pictures
}

/// The JSON the viewer embeds.
fn view_data(html: &str) -> Value {
    let start = html
        .find(r#"<script id="seek-data" type="application/json">"#)
        .unwrap();
    let rest = &html[start..];
    let open = rest.find('>').unwrap() + 1;
    let close = rest.find("</script>").unwrap();
    serde_json::from_str(&rest[open..close]).unwrap()
}

#[test]
fn a_trace_animates_and_views() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("t.json");
    trace(&file, &[]);
    let t: Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    assert_eq!(t["format"], 2);
    let events = t["events"].as_array().unwrap();
    let measurements = t["result"]["measurements"].as_u64().unwrap() as usize;
    let frames = events.iter().filter(|e| e["event"] == "frame").count();
    assert_eq!(frames, measurements, "a frame per decision by default");
    let steps = events.iter().filter(|e| e["event"] == "step").count();
    let absences = events.iter().filter(|e| e["event"] == "absence").count();
    if t["result"]["found"] == true {
        assert_eq!(
            absences,
            steps - 1,
            "every step but the finding one is an absence"
        );
    }
    assert!(
        events
            .iter()
            .filter(|e| e["event"] == "plan")
            .all(|e| e["horizon"].as_u64().is_some_and(|h| h >= 1))
    );

    let gif = tmp.path().join("t.gif");
    let png = tmp.path().join("t.png");
    ok(seek()
        .arg("animate")
        .arg(&file)
        .arg("--out")
        .arg(&gif)
        .arg("--png")
        .arg(&png));
    let bytes = std::fs::read(&gif).unwrap();
    assert_eq!(&bytes[..6], b"GIF89a");
    let pictures = gif_pictures(&bytes);
    // One picture per decision and one at the end of the last plan.
    assert_eq!(pictures.len(), measurements + 1);
    assert_ne!(pictures[0], pictures[pictures.len() - 1]);
    assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
    // The same animation again, byte for byte.
    let again = tmp.path().join("again.gif");
    ok(seek().arg("animate").arg(&file).arg("--out").arg(&again));
    assert_eq!(std::fs::read(&again).unwrap(), bytes);

    let html = tmp.path().join("t.html");
    ok(seek().arg("view").arg(&file).arg("--out").arg(&html));
    let text = std::fs::read_to_string(&html).unwrap();
    assert!(!text.contains("http://") && !text.contains("https://"));
    let data = view_data(&text);
    assert_eq!(data["frames"].as_array().unwrap().len(), measurements);
    assert_eq!(data["robots"][0]["name"], "blmpc");
    assert_eq!(
        data["sources"][0]["cell"],
        serde_json::json!([t["source"]["x"], t["source"]["y"]])
    );
    assert_eq!(
        data["robots"][0]["decisions"].as_array().unwrap().len(),
        measurements
    );
}

#[test]
fn two_traces_share_one_clock() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a.json");
    trace(&a, &[]);
    let b = tmp.path().join("b.json");
    ok(seek()
        .arg("trace")
        .arg(repo().join("configs/tiny.toml"))
        .args([
            "--policy",
            "expected-rate",
            "--episode",
            "0",
            "--scenario",
            "wind",
        ])
        .arg("--out")
        .arg(&b));
    let gif = tmp.path().join("ab.gif");
    ok(seek()
        .arg("animate")
        .args([&a, &b])
        .args([
            "--label",
            "BLMPC",
            "--label",
            "Expected rate",
            "--max-frames",
            "30",
        ])
        .arg("--out")
        .arg(&gif));
    let bytes = std::fs::read(&gif).unwrap();
    let decoder = gif::DecodeOptions::new()
        .read_info(bytes.as_slice())
        .unwrap();
    let one = {
        let one = tmp.path().join("a.gif");
        ok(seek().arg("animate").arg(&a).arg("--out").arg(&one));
        let b = std::fs::read(&one).unwrap();
        gif::DecodeOptions::new()
            .read_info(b.as_slice())
            .unwrap()
            .width()
    };
    assert!(decoder.width() > one, "two panels are wider than one");
    assert!(gif_pictures(&bytes).len() <= 30);
}

#[test]
fn a_trace_of_the_first_format_still_loads() {
    // Written by `seek trace --snapshots 3` before traces had a format, frames or absences.
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/trace-format1.json");
    let text = std::fs::read_to_string(&fixture).unwrap();
    assert!(
        !text.contains("\"format\""),
        "the fixture is of the first format"
    );
    let tmp = tempfile::tempdir().unwrap();
    ok(seek()
        .arg("view")
        .arg(&fixture)
        .arg("--out")
        .arg(tmp.path().join("old.html")));
    let gif = tmp.path().join("old.gif");
    ok(seek().arg("animate").arg(&fixture).arg("--out").arg(&gif));
    assert_eq!(&std::fs::read(&gif).unwrap()[..6], b"GIF89a");
    ok(seek()
        .arg("plot")
        .arg(&fixture)
        .arg("--out")
        .arg(tmp.path().join("old")));
}

#[test]
fn bad_traces_and_outputs_fail_naming_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let good = tmp.path().join("good.json");
    trace(&good, &[]);
    let text = std::fs::read_to_string(&good).unwrap();
    let out = tmp.path().join("out.gif");
    let check = |file: &Path, words: &[&str]| {
        for cmd in ["animate", "view"] {
            let e = fails(seek().arg(cmd).arg(file).arg("--out").arg(&out));
            assert!(e.contains(&file.display().to_string()), "{cmd}: {e}");
            for w in words {
                assert!(e.contains(w), "{cmd}: {e} should say {w}");
            }
        }
        assert!(!out.exists(), "nothing written");
    };

    let newer = tmp.path().join("newer.json");
    std::fs::write(&newer, text.replacen("\"format\":2", "\"format\":99", 1)).unwrap();
    check(&newer, &["format 99", "formats 1 to 2"]);

    let cut = tmp.path().join("cut.json");
    std::fs::write(&cut, &text[..text.len() / 2]).unwrap();
    check(&cut, &["truncated"]);

    let other = tmp.path().join("other.json");
    std::fs::write(&other, r#"{"format": 2, "experiment": "x"}"#).unwrap();
    check(&other, &["not a trace"]);

    let bare = tmp.path().join("bare.json");
    trace(&bare, &["--frames", "0"]);
    check(&bare, &["no posterior frames", "--frames"]);

    let missing = tmp.path().join("missing.json");
    check(&missing, &["cannot read"]);

    let nowhere = tmp.path().join("no-such-folder").join("x.gif");
    for cmd in ["animate", "view"] {
        let e = fails(seek().arg(cmd).arg(&good).arg("--out").arg(&nowhere));
        assert!(e.contains(&nowhere.display().to_string()), "{cmd}: {e}");
    }
}

/// Several sources (SPEC section 15): the viewer lists every source with the time it was
/// found, in the order of the record, and the GIF stars each (its last picture differs from
/// the same trace told of its first source only).
#[test]
fn several_sources_view_and_animate() {
    let tmp = tempfile::tempdir().unwrap();
    let config = tmp.path().join("two.toml");
    std::fs::write(
        &config,
        "name = \"two\"\nepisodes = 1\nseed = 3\n[scenario]\ngrid = [15, 15]\nstart = [12, 2]\n\
         sources = 2\nsource = [[2, 12], [7, 7]]\nmax_time = 5000.0\n[scenario.field]\n\
         model = \"plume\"\n[scenario.sensor]\nmodel = \"poisson\"\n[policies.blmpc]\n\
         kind = \"blmpc\"\n",
    )
    .unwrap();
    let file = tmp.path().join("t.json");
    ok(seek()
        .arg("trace")
        .arg(&config)
        .args(["--policy", "blmpc", "--episode", "0", "--out"])
        .arg(&file));
    let t: Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    assert_eq!(t["result"]["sources_found"], 2);
    let found: Vec<f64> = t["events"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["event"] == "step" && e["found"] == true)
        .map(|e| e["time"].as_f64().unwrap())
        .collect();
    assert_eq!(found.len(), 2);
    let html = tmp.path().join("t.html");
    ok(seek().arg("view").arg(&file).arg("--out").arg(&html));
    let data = view_data(&std::fs::read_to_string(&html).unwrap());
    let sources = data["sources"].as_array().unwrap();
    assert_eq!(sources.len(), 2);
    assert_eq!(sources[0]["cell"], serde_json::json!([2, 12]));
    assert_eq!(sources[1]["cell"], serde_json::json!([7, 7]));
    let mut times: Vec<f64> = sources
        .iter()
        .map(|s| s["found_at"].as_f64().unwrap())
        .collect();
    times.sort_by(f64::total_cmp);
    assert_eq!(times, found);
    // The GIF with both stars, and with the second source's record taken away.
    let gif = tmp.path().join("t.gif");
    ok(seek().arg("animate").arg(&file).arg("--out").arg(&gif));
    let mut one: Value = t.clone();
    one["result"].as_object_mut().unwrap().remove("sources");
    let one_file = tmp.path().join("one.json");
    std::fs::write(&one_file, serde_json::to_string(&one).unwrap()).unwrap();
    let one_gif = tmp.path().join("one.gif");
    ok(seek()
        .arg("animate")
        .arg(&one_file)
        .arg("--out")
        .arg(&one_gif));
    let (two, single) = (
        gif_pictures(&std::fs::read(&gif).unwrap()),
        gif_pictures(&std::fs::read(&one_gif).unwrap()),
    );
    assert_eq!(two.len(), single.len());
    assert_ne!(two[0], single[0], "the second star is drawn");
}
