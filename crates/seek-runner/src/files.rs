//! The files of a run folder, and how they are written so that a crash loses little.
//!
//! A run folder holds:
//!
//! | file | written |
//! |---|---|
//! | `experiment.json` | first, atomically: the resolved configuration |
//! | `episodes.jsonl` | one line appended (one `write`) per finished episode; at the end rewritten atomically in canonical order |
//! | `summary.csv`, `summary.json`, `summary.md` | at the end, atomically |
//!
//! "Atomically" means written to a temporary file in the same folder, synced, and renamed
//! over the target, so a reader sees the old file or the new one, never half of one.

use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::experiment::Layout;
use crate::record::EpisodeRecord;
use crate::summary::Summary;
use crate::{Error, Result};

/// The episodes, one JSON object per line.
pub const EPISODES: &str = "episodes.jsonl";
/// The resolved configuration.
pub const EXPERIMENT: &str = "experiment.json";
/// Summary for spreadsheets and scripts.
pub const SUMMARY_CSV: &str = "summary.csv";
/// Summary for scripts.
pub const SUMMARY_JSON: &str = "summary.json";
/// Summary for people.
pub const SUMMARY_MD: &str = "summary.md";

/// Writes `contents` to `path` through a temporary file and a rename.
///
/// # Errors
/// Any I/O error, naming the file.
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp-{}", std::process::id()));
    let write = || -> std::io::Result<()> {
        let mut f = File::create(&tmp)?;
        f.write_all(contents)?;
        f.sync_all()?;
        fs::rename(&tmp, path)
    };
    write().map_err(|e| {
        let _ = fs::remove_file(&tmp);
        Error::io(path, e)
    })
}

/// The records of the text of an `episodes.jsonl`, and the length of its good part.
#[derive(Debug, Clone, PartialEq)]
pub struct ParsedEpisodes {
    /// The records, in file order.
    pub records: Vec<EpisodeRecord>,
    /// Bytes up to the end of the last good line: shorter than the text when its last line
    /// is incomplete or does not parse (a run killed while writing it).
    pub good_len: usize,
}

/// Parses the text of an `episodes.jsonl`: one record per line, blank lines skipped. A last
/// line that is incomplete or does not parse is left out (see [`ParsedEpisodes::good_len`]);
/// any other bad line is an error naming its 1-based line number.
///
/// # Errors
/// The line number of a bad line that is not the last, with what is wrong.
pub fn parse_episodes(bytes: &[u8]) -> std::result::Result<ParsedEpisodes, (usize, String)> {
    let mut records = Vec::new();
    let mut offset = 0usize;
    let lines: Vec<&[u8]> = bytes.split_inclusive(|&b| b == b'\n').collect();
    for (i, line) in lines.iter().enumerate() {
        let complete = line.ends_with(b"\n");
        let text = std::str::from_utf8(line).unwrap_or("").trim();
        let parsed = if text.is_empty() && complete {
            offset += line.len();
            continue;
        } else if complete {
            serde_json::from_str::<EpisodeRecord>(text).ok()
        } else {
            None
        };
        match parsed {
            Some(r) => records.push(r),
            None if i + 1 == lines.len() => break,
            None => return Err((i + 1, "not an episode record".into())),
        }
        offset += line.len();
    }
    Ok(ParsedEpisodes {
        records,
        good_len: offset,
    })
}

/// Reads `episodes.jsonl` ([`parse_episodes`]). A last line that is incomplete or does not
/// parse (a run killed while writing it) is left out and, with `repair`, cut from the file;
/// any other bad line is an error. A missing file has no records.
///
/// # Errors
/// I/O errors, and a bad line other than the last.
pub fn read_episodes(path: &Path, repair: bool) -> Result<Vec<EpisodeRecord>> {
    let bytes = match fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(Error::io(path, e)),
    };
    let parsed = parse_episodes(&bytes).map_err(|(line, message)| Error::Record {
        path: path.to_owned(),
        line,
        message,
    })?;
    if repair && parsed.good_len < bytes.len() {
        let f = OpenOptions::new()
            .write(true)
            .open(path)
            .map_err(|e| Error::io(path, e))?;
        f.set_len(parsed.good_len as u64)
            .map_err(|e| Error::io(path, e))?;
    }
    Ok(parsed.records)
}

/// Appends finished episodes to `episodes.jsonl`, one `write` per line, so a killed run
/// loses at most the episodes in flight (and leaves at most one torn last line).
#[derive(Debug)]
pub struct EpisodeLog {
    path: PathBuf,
    file: File,
}

impl EpisodeLog {
    /// Opens (creating) the log for appending.
    ///
    /// # Errors
    /// I/O errors.
    pub fn open(path: &Path) -> Result<Self> {
        let file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(|e| Error::io(path, e))?;
        Ok(Self {
            path: path.to_owned(),
            file,
        })
    }

    /// Appends one record.
    ///
    /// # Errors
    /// I/O errors.
    pub fn append(&mut self, record: &EpisodeRecord) -> Result<()> {
        let mut line = record.to_line();
        line.push('\n');
        self.file
            .write_all(line.as_bytes())
            .and_then(|()| self.file.flush())
            .map_err(|e| Error::io(&self.path, e))
    }
}

/// The canonical order of records: the experiment's (variant, policy, episode) order.
/// Records the experiment does not have sort last, by their own fields.
pub fn sort_canonically(layout: &Layout, records: &mut [EpisodeRecord]) {
    records.sort_by_cached_key(|r| {
        (
            layout.find_job(&r.scenario, &r.policy, r.episode),
            r.scenario.clone(),
            r.policy.clone(),
            r.episode,
        )
    });
}

/// Writes `episodes.jsonl` (canonically ordered) and the three summaries into `dir`.
///
/// # Errors
/// I/O errors.
pub fn write_results(
    dir: &Path,
    layout: &Layout,
    records: &mut [EpisodeRecord],
) -> Result<Summary> {
    sort_canonically(layout, records);
    let mut text = String::new();
    for r in records.iter() {
        text.push_str(&r.to_line());
        text.push('\n');
    }
    write_atomic(&dir.join(EPISODES), text.as_bytes())?;
    let summary = Summary::new(layout, records);
    write_atomic(&dir.join(SUMMARY_CSV), summary.to_csv().as_bytes())?;
    write_atomic(&dir.join(SUMMARY_JSON), summary.to_json().as_bytes())?;
    write_atomic(&dir.join(SUMMARY_MD), summary.to_markdown().as_bytes())?;
    Ok(summary)
}

/// The contents of `experiment.json` for a resolved configuration.
fn experiment_file(resolved: &Value) -> Value {
    serde_json::json!({
        "seek_version": env!("CARGO_PKG_VERSION"),
        "experiment": resolved,
    })
}

/// The first place where two JSON values differ, as a path (`variants[0].episodes`).
fn first_difference(a: &Value, b: &Value, at: &str) -> Option<String> {
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            for k in x.keys().chain(y.keys()) {
                let path = if at.is_empty() {
                    k.clone()
                } else {
                    format!("{at}.{k}")
                };
                match (x.get(k), y.get(k)) {
                    (Some(p), Some(q)) => {
                        if let Some(d) = first_difference(p, q, &path) {
                            return Some(d);
                        }
                    }
                    _ => return Some(path),
                }
            }
            None
        }
        (Value::Array(x), Value::Array(y)) => {
            for (i, (p, q)) in x.iter().zip(y).enumerate() {
                if let Some(d) = first_difference(p, q, &format!("{at}[{i}]")) {
                    return Some(d);
                }
            }
            (x.len() != y.len()).then(|| format!("{at} (length)"))
        }
        _ => (a != b).then(|| at.to_owned()),
    }
}

/// Reads the resolved configuration stored in `dir`, if any.
///
/// # Errors
/// I/O errors or a file that is not JSON.
pub fn read_experiment(dir: &Path) -> Result<Option<Value>> {
    let path = dir.join(EXPERIMENT);
    match fs::read_to_string(&path) {
        Ok(text) => {
            let v: Value =
                serde_json::from_str(&text).map_err(|cause| Error::Json { path, cause })?;
            Ok(Some(v.get("experiment").cloned().unwrap_or(Value::Null)))
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(Error::io(path, e)),
    }
}

/// Checks that `stored` (an `experiment.json`'s configuration) is `current`.
///
/// # Errors
/// [`Error::Mismatch`] naming the first difference.
pub fn check_same_experiment(dir: &Path, stored: &Value, current: &Value) -> Result<()> {
    match first_difference(stored, current, "") {
        None => Ok(()),
        Some(at) => Err(Error::Mismatch(format!(
            "{} holds results of another configuration (its {EXPERIMENT} differs at {at}); use another --out or remove that folder",
            dir.display()
        ))),
    }
}

/// Writes `experiment.json` (the resolved configuration `resolved`) into `dir`.
///
/// # Errors
/// I/O errors.
pub fn write_experiment(dir: &Path, resolved: &Value) -> Result<()> {
    let mut text = serde_json::to_string_pretty(&experiment_file(resolved)).expect("plain data");
    text.push('\n');
    write_atomic(&dir.join(EXPERIMENT), text.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(episode: u64) -> EpisodeRecord {
        EpisodeRecord {
            scenario: "s".into(),
            policy: "p".into(),
            episode,
            seed: 1,
            trajectory_length: 3,
            moves: 2,
            measurements: 1,
            search_time: 8.0,
            found: true,
            final_entropy: 0.1,
            wall_us: 5,
            start: seek_core::Cell::new(0, 0),
            source: seek_core::Cell::new(1, 1),
            world_seed: 2,
            run_seed: 3,
            unproven_plans: 0,
            release_rate_mean: None,
            wind_angle_mean: None,
            release_rate_true: None,
            wind_angle_true: None,
            contradicted: false,
            robots: None,
            rounds: None,
            sources: None,
            sources_found: None,
        }
    }

    #[test]
    fn a_torn_last_line_is_dropped_and_cut() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(EPISODES);
        assert!(
            read_episodes(&path, true).unwrap().is_empty(),
            "no file, no records"
        );
        let mut log = EpisodeLog::open(&path).unwrap();
        log.append(&record(0)).unwrap();
        log.append(&record(1)).unwrap();
        let good = fs::read(&path).unwrap();
        let mut torn = good.clone();
        torn.extend_from_slice(b"{\"scenario\":\"s\",\"pol");
        fs::write(&path, &torn).unwrap();
        assert_eq!(read_episodes(&path, false).unwrap(), [record(0), record(1)]);
        assert_eq!(fs::read(&path).unwrap(), torn, "left alone without repair");
        assert_eq!(read_episodes(&path, true).unwrap().len(), 2);
        assert_eq!(fs::read(&path).unwrap(), good, "cut with repair");
        // A bad line that is not the last is an error naming it.
        let mut bad = b"garbage\n".to_vec();
        bad.extend_from_slice(&good);
        fs::write(&path, &bad).unwrap();
        let e = read_episodes(&path, true).unwrap_err().to_string();
        assert!(e.ends_with(":1: not an episode record"), "{e}");
    }

    #[test]
    fn atomic_writes_replace_whole_files() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.csv");
        write_atomic(&path, b"one").unwrap();
        write_atomic(&path, b"two").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"two");
        assert_eq!(
            fs::read_dir(dir.path()).unwrap().count(),
            1,
            "no temporary left"
        );
    }

    #[test]
    fn differences_are_located() {
        let a = serde_json::json!({"name": "x", "variants": [{"episodes": 3}]});
        let b = serde_json::json!({"name": "x", "variants": [{"episodes": 4}]});
        assert_eq!(
            first_difference(&a, &b, "").as_deref(),
            Some("variants[0].episodes")
        );
        assert_eq!(first_difference(&a, &a, ""), None);
    }
}
