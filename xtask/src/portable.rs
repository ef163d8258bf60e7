//! `cargo xtask portable`: results must not depend on the CPU (nor on the platform's math
//! library). Runs a reduced reproduction natively and under user-mode emulation of a CPU
//! without FMA (`qemu-x86_64 -cpu SandyBridge`, where glibc's `exp` and `log` take other
//! code paths than on the machines the results were made on), and fails unless every
//! episode record is identical in every field but `wall_us`.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, Result, bail, ensure};
use serde_json::Value;

use crate::{Workspace, read_jsonl};

/// The emulated CPU when none is given: x86-64 with AVX but without AVX2 and FMA.
pub(crate) const DEFAULT_CPU: &str = "SandyBridge";

/// The reduced reproduction: configuration, its `name`, and episodes per (scenario,
/// policy) (`None`: the configuration's own): 16 + 100 + 300 episodes, the Table I ones
/// both scenarios of BLMPC and expected rate, the isotropic ones infotaxis, space-aware
/// infotaxis and the tree search, where a libm that differs once changes
/// `final_entropy` in most records.
const RUNS: [(&str, &str, Option<u64>); 3] = [
    ("configs/tiny.toml", "tiny", None),
    ("configs/table1.toml", "table1", Some(25)),
    (
        "configs/otto-isotropic-19.toml",
        "otto-isotropic-19",
        Some(100),
    ),
];

/// Runs the reduced reproduction natively and under `qemu-x86_64 -cpu CPU`, with the given
/// `seek` binary or the release build, and compares the records.
pub(crate) fn portable(ws: &Workspace, cpu: &str, seek: Option<&Path>) -> Result<()> {
    let qemu = which("qemu-x86_64").context(
        "qemu-x86_64 not found: install Debian's `qemu-user` package (apt-get install qemu-user)",
    )?;
    let exe = match seek {
        Some(path) => path.to_path_buf(),
        None => ws.seek_binary()?.to_path_buf(),
    };
    let scratch = ws.scratch("portable")?;
    let (mut compared, mut differing) = (0, 0);
    for (config, name, episodes) in RUNS {
        let mut records = Vec::new();
        for side in ["native", "emulated"] {
            let out = scratch.join(side);
            let out_str = out.to_str().context("scratch path is not UTF-8")?;
            let mut args = vec!["run", config, "--out", out_str, "--quiet"];
            let n = episodes.map(|n| n.to_string());
            if let Some(n) = &n {
                args.extend(["--episodes", n]);
            }
            let mut cmd = if side == "native" {
                Command::new(&exe)
            } else {
                let mut c = Command::new(&qemu);
                c.args(["-cpu", cpu]).arg(&exe);
                c
            };
            let start = Instant::now();
            // Captured, and shown on failure only: qemu warns about every CPUID feature
            // it cannot emulate.
            let output = cmd
                .current_dir(&ws.root)
                .args(&args)
                .output()
                .with_context(|| format!("running seek {side}"))?;
            ensure!(
                output.status.success(),
                "`seek {}` ({side}) failed:\n{}",
                args.join(" "),
                String::from_utf8_lossy(&output.stderr)
            );
            eprintln!(
                "{config}: {side} run in {:.0} s",
                start.elapsed().as_secs_f64()
            );
            records.push(by_episode(&out.join(name).join("episodes.jsonl"))?);
        }
        let (native, emulated) = (&records[0], &records[1]);
        ensure!(
            native.keys().eq(emulated.keys()),
            "{config}: the two runs hold different episodes"
        );
        // Per field, how many records differ in it.
        let mut fields: BTreeMap<&str, usize> = BTreeMap::new();
        let mut diff = 0;
        for (key, a) in native {
            let b = &emulated[key];
            if a != b {
                diff += 1;
                for (field, va) in a {
                    if b.get(field) != Some(va) {
                        *fields.entry(field.as_str()).or_default() += 1;
                    }
                }
            }
        }
        eprintln!(
            "{config}: {} records, {diff} differ{}",
            native.len(),
            if fields.is_empty() {
                String::new()
            } else {
                format!(" (records per field: {fields:?})")
            }
        );
        compared += native.len();
        differing += diff;
    }
    if differing > 0 {
        bail!(
            "{differing} of {compared} episode records differ between the native run and \
             `qemu-x86_64 -cpu {cpu}`: a result depends on the CPU"
        );
    }
    eprintln!("{compared} episode records identical natively and under -cpu {cpu}");
    Ok(())
}

/// An episode's record without `wall_us` (real time), keyed by (scenario, policy, episode).
type Records = BTreeMap<(String, String, u64), serde_json::Map<String, Value>>;

fn by_episode(path: &Path) -> Result<Records> {
    let mut out = Records::new();
    for v in read_jsonl(path)? {
        let Value::Object(mut map) = v else {
            bail!("{}: a record that is not an object", path.display())
        };
        map.remove("wall_us");
        let key = (
            map.get("scenario")
                .and_then(Value::as_str)
                .unwrap_or("")
                .to_owned(),
            map.get("policy")
                .and_then(Value::as_str)
                .unwrap_or("")
                .to_owned(),
            map.get("episode")
                .and_then(Value::as_u64)
                .with_context(|| format!("{}: a record without an episode", path.display()))?,
        );
        ensure!(
            out.insert(key.clone(), map).is_none(),
            "{}: episode {key:?} twice",
            path.display()
        );
    }
    Ok(out)
}

/// The first `name` on `PATH`.
fn which(name: &str) -> Option<std::path::PathBuf> {
    std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|dir| dir.join(name))
            .find(|p| p.is_file())
    })
}
