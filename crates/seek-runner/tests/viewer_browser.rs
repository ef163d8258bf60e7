//! The HTML viewer in a real browser: headless Chromium opens a viewer written by `seek
//! view`, moves its time slider from the first position to the last (through the slider's
//! own input event, the page's `#selftest` mode), and the map it draws must change.
//!
//! Skips, saying so, when no Chromium is installed (Debian: `apt-get install chromium`;
//! `.ci/run` installs it). `SEEK_CHROMIUM` names the browser if it is not on the PATH as
//! `chromium`, `chromium-browser` or `google-chrome`.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

fn seek() -> Command {
    Command::new(env!("CARGO_BIN_EXE_seek"))
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The browser: `SEEK_CHROMIUM`, else the first of the usual names on the PATH.
fn chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("SEEK_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    ["chromium", "chromium-browser", "google-chrome"]
        .iter()
        .flat_map(|name| std::env::split_paths(&path).map(move |dir| dir.join(name)))
        .find(|p| p.is_file())
}

/// Runs the browser headless on `url` with `extra` flags; its standard output. A browser
/// that has not finished after 120 s is killed and the test fails.
fn headless(browser: &Path, profile: &Path, extra: &[String], url: &str) -> String {
    let mut child = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--virtual-time-budget=5000",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(extra)
        .arg(url)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("the browser starts");
    let clock = Instant::now();
    while child.try_wait().expect("waiting for the browser").is_none() {
        if clock.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("the browser did not finish in 120 s");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let out = child.wait_with_output().expect("the browser's output");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn the_viewer_draws_another_frame_when_the_slider_moves() {
    let Some(browser) = chromium() else {
        eprintln!(
            "skipping the browser test: no chromium on the PATH (Debian: apt-get install chromium; or set SEEK_CHROMIUM)"
        );
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let trace = tmp.path().join("t.json");
    let status = seek()
        .arg("trace")
        .arg(repo().join("configs/tiny.toml"))
        .args(["--policy", "blmpc", "--episode", "0", "--scenario", "wind"])
        .arg("--out")
        .arg(&trace)
        .status()
        .unwrap();
    assert!(status.success());
    let html = tmp.path().join("view.html");
    let status = seek()
        .arg("view")
        .arg(&trace)
        .arg("--out")
        .arg(&html)
        .status()
        .unwrap();
    assert!(status.success());
    let url = format!("file://{}#selftest", html.display());

    let dom = headless(
        &browser,
        &tmp.path().join("profile-dom"),
        &["--dump-dom".to_owned()],
        &url,
    );
    let start = dom
        .find(r#"<pre id="selftest">"#)
        .unwrap_or_else(|| panic!("no self-test block in the page:\n{dom}"));
    let rest = &dom[start + r#"<pre id="selftest">"#.len()..];
    let text = &rest[..rest.find("</pre>").unwrap()];
    assert!(!text.is_empty(), "the page's script did not run to the end");
    let report: Value = serde_json::from_str(&text.replace("&amp;", "&")).unwrap();
    assert_eq!(report["ok"], true);
    assert!(report["positions"].as_u64().unwrap() >= 2);
    let (first, last) = (&report["first"], &report["last"]);
    // Something was drawn (a heatmap, markers), and the last position draws another map.
    assert!(first["colours"].as_u64().unwrap() >= 4, "{report}");
    assert!(last["colours"].as_u64().unwrap() >= 4, "{report}");
    assert_ne!(
        first["hash"], last["hash"],
        "the slider changed nothing: {report}"
    );
    assert!(
        first["status"]
            .as_str()
            .unwrap()
            .contains("measurement 1 of"),
        "{report}"
    );
    assert!(
        last["status"].as_str().unwrap().contains("found"),
        "{report}"
    );

    // A screenshot of the page: a picture of the size asked for.
    let shot = tmp.path().join("view.png");
    headless(
        &browser,
        &tmp.path().join("profile-shot"),
        &[
            format!("--screenshot={}", shot.display()),
            "--window-size=1100,900".to_owned(),
            "--hide-scrollbars".to_owned(),
        ],
        &format!("file://{}#k=3", html.display()),
    );
    let png = std::fs::read(&shot).expect("a screenshot");
    assert_eq!(&png[1..4], b"PNG");
    let (w, h) = (
        u32::from_be_bytes(png[16..20].try_into().unwrap()),
        u32::from_be_bytes(png[20..24].try_into().unwrap()),
    );
    assert_eq!((w, h), (1100, 900));
}
