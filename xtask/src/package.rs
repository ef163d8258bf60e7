//! `cargo xtask package [--check]`: the library crates as a registry would receive them.
//!
//! Every publishable workspace member (all but `publish = false` ones) is packaged with
//! `cargo package`, in dependency order, and each package is verified: cargo unpacks it
//! under `target/package/` and builds it from there, its workspace siblings resolved to
//! their own packages, never to the workspace. Nothing is uploaded.
//!
//! `--check` also checks the metadata a registry page needs (description, licence,
//! readme, keywords, categories, documentation, rust-version), and plays a new user: a
//! scratch crate outside the workspace depends on `seek-bayes` by version, as from a
//! registry, with `[patch.crates-io]` pointing `seek-bayes` and its `seek` dependencies at
//! their unpacked `.crate` files, and runs the example of `seek-bayes`' front page (the
//! same code as its README's, which is checked too) as its `main`.

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail, ensure};
use serde_json::Value;

use crate::Workspace;

/// The crate whose front-page example the outside crate runs.
const OUTSIDE_DEPENDS_ON: &str = "seek-bayes";

/// The dev profile the packages are built with, as `--config` settings.
///
/// Cargo verifies a package as a workspace of its own, in the workspace's target folder
/// but without the workspace's profiles, so with cargo's default dev profile: unoptimised,
/// with full debug information, which for `faer`'s and `plotters`' generics is much of
/// the compiling. The check is that each package builds, not how it can be debugged.
/// (The workspace's own profile would not help: the test build's dependencies carry the
/// whole workspace's features, so their hashes differ, and every one was compiled again,
/// at opt-level 3, which took longer.)
const VERIFY_PROFILE: [&str; 1] = ["profile.dev.debug=false"];

/// A publishable workspace member.
struct Member {
    name: String,
    version: String,
    /// Its metadata, as `cargo metadata` reports it.
    json: Value,
}

/// Removes the unpacked sources of earlier packages of these members from cargo's home.
///
/// `cargo package` verifies each member against its siblings' packages through a local
/// overlay registry (`$CARGO_HOME/registry/src/-HASH/`), and cargo reuses a source it has
/// unpacked there before for the same name and version. A machine that packaged an older
/// state of the workspace (the same version, other contents) would then build the new
/// packages against the old ones. Only those overlay folders (their names start with `-`;
/// real registries' do not) are touched.
fn clear_stale_overlays(members: &[Member]) -> Result<()> {
    let home = std::env::var_os("CARGO_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cargo")));
    let Some(src) = home.map(|h| h.join("registry").join("src")) else {
        return Ok(());
    };
    let Ok(registries) = fs::read_dir(&src) else {
        return Ok(());
    };
    for registry in registries.flatten() {
        if !registry.file_name().to_string_lossy().starts_with('-') {
            continue;
        }
        for m in members {
            let unpacked = registry.path().join(format!("{}-{}", m.name, m.version));
            if unpacked.exists() {
                fs::remove_dir_all(&unpacked)
                    .with_context(|| format!("removing {}", unpacked.display()))?;
            }
        }
    }
    Ok(())
}

/// Runs the task; `check` adds the metadata check and the outside crate.
pub(crate) fn package(ws: &Workspace, check: bool) -> Result<()> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let metadata = cargo_metadata(&ws.root, &cargo)?;
    let members = publishable(&metadata)?;
    if check {
        check_metadata(&members)?;
    }

    clear_stale_overlays(&members)?;
    let mut args = vec!["package", "--locked", "--allow-dirty"];
    for setting in VERIFY_PROFILE {
        args.extend(["--config", setting]);
    }
    for m in &members {
        args.extend(["--package", m.name.as_str()]);
    }
    eprintln!("cargo {}", args.join(" "));
    let status = Command::new(&cargo)
        .current_dir(&ws.root)
        .args(&args)
        .status()
        .context("running cargo package")?;
    ensure!(status.success(), "cargo package failed");
    let package_dir = target_dir(&metadata)?.join("package");
    for m in &members {
        let file = package_dir.join(format!("{}-{}.crate", m.name, m.version));
        ensure!(file.exists(), "no package at {}", file.display());
    }
    let names: Vec<&str> = members.iter().map(|m| m.name.as_str()).collect();
    eprintln!(
        "{} crates packaged and built from their packages: {}",
        members.len(),
        names.join(", ")
    );

    if check {
        let target = target_dir(&metadata)?;
        outside_crate(ws, &cargo, &members, &package_dir, &target)?;
    }
    Ok(())
}

/// `cargo metadata` of the workspace, without the registry's packages.
fn cargo_metadata(root: &Path, cargo: &std::ffi::OsStr) -> Result<Value> {
    let out = Command::new(cargo)
        .current_dir(root)
        .args(["metadata", "--format-version", "1", "--no-deps", "--locked"])
        .output()
        .context("running cargo metadata")?;
    ensure!(
        out.status.success(),
        "cargo metadata failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).context("parsing cargo metadata")
}

fn target_dir(metadata: &Value) -> Result<PathBuf> {
    metadata["target_directory"]
        .as_str()
        .map(PathBuf::from)
        .context("cargo metadata has no target_directory")
}

/// The workspace members that may be published (`publish` not `false`), in name order.
fn publishable(metadata: &Value) -> Result<Vec<Member>> {
    let packages = metadata["packages"]
        .as_array()
        .context("cargo metadata has no packages")?;
    let mut members: Vec<Member> = packages
        .iter()
        // `publish` is null when any registry may take the crate, `[]` for `publish = false`.
        .filter(|p| p["publish"].as_array().is_none_or(|r| !r.is_empty()))
        .map(|p| {
            Ok(Member {
                name: p["name"].as_str().context("package without a name")?.into(),
                version: p["version"]
                    .as_str()
                    .context("package without a version")?
                    .into(),
                json: p.clone(),
            })
        })
        .collect::<Result<_>>()?;
    members.sort_by(|a, b| a.name.cmp(&b.name));
    ensure!(!members.is_empty(), "no publishable crate in the workspace");
    Ok(members)
}

/// The fields a registry page shows, present in every publishable crate.
fn check_metadata(members: &[Member]) -> Result<()> {
    let mut missing = Vec::new();
    for m in members {
        let p = &m.json;
        for key in [
            "description",
            "license",
            "readme",
            "documentation",
            "rust_version",
        ] {
            if p[key].as_str().is_none_or(str::is_empty) {
                missing.push(format!("{}: {key}", m.name));
            }
        }
        let keywords = p["keywords"].as_array().map_or(0, Vec::len);
        if !(1..=5).contains(&keywords) {
            missing.push(format!("{}: 1 to 5 keywords, got {keywords}", m.name));
        }
        if p["categories"].as_array().is_none_or(Vec::is_empty) {
            missing.push(format!("{}: categories", m.name));
        }
        let documentation = p["documentation"].as_str().unwrap_or_default();
        let expected = format!("https://docs.rs/{}", m.name);
        if !documentation.is_empty() && documentation != expected {
            missing.push(format!(
                "{}: documentation should be {expected}, got {documentation}",
                m.name
            ));
        }
        if let Some(readme) = p["readme"].as_str() {
            let manifest = p["manifest_path"].as_str().context("no manifest_path")?;
            let path = Path::new(manifest)
                .parent()
                .context("manifest in no folder")?
                .join(readme);
            if !path.is_file() {
                missing.push(format!(
                    "{}: readme {} does not exist",
                    m.name,
                    path.display()
                ));
            }
        }
    }
    if !missing.is_empty() {
        bail!(
            "registry metadata missing or wrong:\n  {}",
            missing.join("\n  ")
        );
    }
    eprintln!("registry metadata complete for {} crates", members.len());
    Ok(())
}

/// The workspace crates `name` depends on (normal dependencies, transitively), itself
/// included.
fn seek_closure(members: &[Member], name: &str) -> Result<BTreeSet<String>> {
    let mut closure = BTreeSet::new();
    let mut todo = vec![name.to_string()];
    while let Some(n) = todo.pop() {
        if !closure.insert(n.clone()) {
            continue;
        }
        let member = members
            .iter()
            .find(|m| m.name == n)
            .with_context(|| format!("{n} is not a publishable workspace crate"))?;
        for dep in member.json["dependencies"].as_array().into_iter().flatten() {
            let is_normal = dep["kind"].is_null();
            let dep_name = dep["name"].as_str().unwrap_or_default();
            if is_normal && members.iter().any(|m| m.name == dep_name) {
                todo.push(dep_name.to_string());
            }
        }
    }
    Ok(closure)
}

/// Builds and runs the outside crate against the packaged crates.
fn outside_crate(
    ws: &Workspace,
    cargo: &std::ffi::OsStr,
    members: &[Member],
    package_dir: &Path,
    target: &Path,
) -> Result<()> {
    let scratch = ws.scratch("outside-crate")?;
    let unpacked = scratch.join("packages");
    fs::create_dir_all(&unpacked)?;
    let closure = seek_closure(members, OUTSIDE_DEPENDS_ON)?;
    let mut patches = String::new();
    let mut dependencies = String::new();
    for m in members.iter().filter(|m| closure.contains(&m.name)) {
        let file = package_dir.join(format!("{}-{}.crate", m.name, m.version));
        let status = Command::new("tar")
            .arg("-xzf")
            .arg(&file)
            .arg("-C")
            .arg(&unpacked)
            .status()
            .context("running tar (needed to unpack the .crate files)")?;
        ensure!(status.success(), "tar could not unpack {}", file.display());
        let dir = unpacked.join(format!("{}-{}", m.name, m.version));
        ensure!(
            dir.join("Cargo.toml").is_file(),
            "no Cargo.toml in {}",
            dir.display()
        );
        patches.push_str(&format!(
            "{} = {{ path = {:?} }}\n",
            m.name,
            dir.display().to_string()
        ));
        dependencies.push_str(&format!("{} = \"{}\"\n", m.name, m.version));
    }

    let bayes = unpacked.join(format!(
        "{OUTSIDE_DEPENDS_ON}-{}",
        members
            .iter()
            .find(|m| m.name == OUTSIDE_DEPENDS_ON)
            .map(|m| m.version.as_str())
            .unwrap_or_default()
    ));
    let example = front_page_example(&bayes)?;

    let crate_dir = scratch.join("outside");
    fs::create_dir_all(crate_dir.join("src"))?;
    fs::write(
        crate_dir.join("Cargo.toml"),
        format!(
            "# A new user's crate: the seek crates by version, as from a registry, patched to\n\
             # their packages; its own workspace, not seek's.\n\
             [package]\nname = \"outside\"\nversion = \"0.0.0\"\nedition = \"2024\"\npublish = false\n\n\
             [dependencies]\n{dependencies}\n[patch.crates-io]\n{patches}\n[workspace]\n"
        ),
    )?;
    fs::write(crate_dir.join("src").join("main.rs"), &example)?;
    // The workspace's lock file pins the registry dependencies to the versions the
    // workspace is tested with; cargo drops what the outside crate does not use.
    fs::copy(ws.root.join("Cargo.lock"), crate_dir.join("Cargo.lock"))?;

    eprintln!(
        "outside crate {} depends on the packaged {}; running its front-page example",
        crate_dir.display(),
        closure.iter().cloned().collect::<Vec<_>>().join(", ")
    );
    // The target folder `cargo package` verified in (the workspace's, not
    // `target/package`) and the same profile, so the registry dependencies built there for
    // the packages' verification are not built again.
    let mut args = vec!["run", "--quiet"];
    for setting in VERIFY_PROFILE {
        args.extend(["--config", setting]);
    }
    let status = Command::new(cargo)
        .current_dir(&crate_dir)
        .env("CARGO_TARGET_DIR", target)
        .args(&args)
        .status()
        .context("running cargo run in the outside crate")?;
    ensure!(
        status.success(),
        "the outside crate failed to build or run {OUTSIDE_DEPENDS_ON}'s example"
    );
    eprintln!("the packaged {OUTSIDE_DEPENDS_ON}'s example ran in the outside crate");
    Ok(())
}

/// The code of the first example on a packaged crate's front page (`//!` in `src/lib.rs`),
/// checked to be the same as its README's first ` ```rust ` block.
fn front_page_example(package: &Path) -> Result<String> {
    let lib = fs::read_to_string(package.join("src").join("lib.rs"))
        .with_context(|| format!("reading {}/src/lib.rs", package.display()))?;
    let front: String = lib
        .lines()
        .map_while(|l| l.strip_prefix("//!"))
        .map(|l| l.strip_prefix(' ').unwrap_or(l))
        .collect::<Vec<_>>()
        .join("\n");
    let from_lib = first_block(&front, "```\n")
        .with_context(|| format!("no example on the front page of {}", package.display()))?;
    let readme = fs::read_to_string(package.join("README.md"))
        .with_context(|| format!("reading {}/README.md", package.display()))?;
    let from_readme = first_block(&readme, "```rust\n")
        .with_context(|| format!("no ```rust example in {}/README.md", package.display()))?;
    ensure!(
        from_lib == from_readme,
        "the front-page example of {} differs from its README's; keep them the same",
        package.display()
    );
    ensure!(
        from_lib.contains("fn main"),
        "the example of {} has no `fn main`, so it cannot run as a program",
        package.display()
    );
    Ok(from_lib)
}

/// The text between the first line `open` (without its newline, alone on its line) and
/// the next line "```".
fn first_block(text: &str, open: &str) -> Option<String> {
    let open = open.trim_end();
    let mut lines = text.lines().skip_while(|l| l.trim_end() != open);
    lines.next()?;
    let body: Vec<&str> = lines.take_while(|l| l.trim_end() != "```").collect();
    Some(body.join("\n") + "\n")
}
