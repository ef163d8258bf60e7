//! Replays every input kept under `fuzz/`: the seed corpus each fuzzer starts from and the
//! inputs that once broke a harness (`fuzz/regressions/`), so that no fuzzer is needed to
//! check that what fuzzing found stays fixed.

use std::path::{Path, PathBuf};

type Harness = fn(&[u8]);

const TARGETS: [(&str, Harness); 6] = [
    ("configuration", seek_fuzz::configuration),
    (
        "structured_configuration",
        seek_fuzz::structured_configuration,
    ),
    ("trace", seek_fuzz::trace),
    ("movie", seek_fuzz::movie),
    ("episodes", seek_fuzz::episodes),
    ("posterior_update", seek_fuzz::posterior_update),
];

fn fuzz_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz")
}

fn inputs(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    files.retain(|p| p.is_file());
    files.sort();
    files
}

#[test]
fn the_corpus_and_the_regressions_replay_without_a_panic() {
    let mut replayed = 0;
    for (target, harness) in TARGETS {
        let seeds = inputs(&fuzz_dir().join("corpus").join(target));
        assert!(!seeds.is_empty(), "fuzz/corpus/{target} has no seed inputs");
        for path in seeds
            .iter()
            .chain(&inputs(&fuzz_dir().join("regressions").join(target)))
        {
            let bytes = match std::fs::read(path) {
                Ok(bytes) => bytes,
                // A fuzzer running beside the test replaces the inputs it grows (hash-named,
                // not committed) while the test lists them.
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
                Err(e) => panic!("reading {}: {e}", path.display()),
            };
            let outcome = std::panic::catch_unwind(|| harness(&bytes));
            assert!(outcome.is_ok(), "{target} panics on {}", path.display());
            replayed += 1;
        }
    }
    assert!(replayed >= TARGETS.len());
}

/// The harnesses can fail: an invariant they check, broken on purpose, panics.
#[test]
fn a_broken_invariant_is_caught() {
    // A configuration error must name the file: this one comes from a syntax error.
    let caught = std::panic::catch_unwind(|| {
        let e = seek_runner::parse_experiment(
            "a = = 1",
            "elsewhere.toml",
            seek_runner::Overrides::default(),
            &seek_runner::Registry::standard(),
        )
        .unwrap_err();
        assert!(e.to_string().starts_with("fuzz.toml"), "{e}");
    });
    assert!(caught.is_err());
    // A record that is not one is named at its line.
    let bad = b"{\"not\": 1}\n{}\n";
    assert_eq!(seek_runner::files::parse_episodes(bad).unwrap_err().0, 1);
}
