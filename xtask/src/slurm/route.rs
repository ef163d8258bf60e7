//! The route as `docs/running-at-scale.md` writes it: the job script, the submission and the
//! rerun of a failed task, taken from the doc's own code blocks so that the check runs what
//! a reader copies.
//!
//! A one-node test cluster cannot take the doc's sixteen tasks of eight cores on a shared
//! file system, so a few literal strings are replaced, each of which must be in the block:
//! when the doc changes them, the check fails and says which one, instead of testing a
//! text nobody reads.

use anyhow::{Context, Result, bail, ensure};

/// The documentation page the route is read from, relative to the workspace root.
pub(crate) const DOC: &str = "docs/running-at-scale.md";

/// The section of [`DOC`] that holds the route.
const SECTION: &str = "## A Slurm job array";

/// The line that names the job script's block.
const SCRIPT_LABEL: &str = "`table1.sbatch`:";

/// The doc's results folder on a shared file system.
const DOC_RESULTS: &str = "/shared/results";

/// The three shell blocks of the route, as the doc writes them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Route {
    /// `table1.sbatch`, the job array's script.
    pub(crate) script: String,
    /// Submits the array and the merge that waits for it; sets `array` and `merge`.
    pub(crate) submit: String,
    /// Reruns one failed task and submits the merge again; reads `array` and `merge`,
    /// sets `merge`.
    pub(crate) rerun: String,
}

/// What the test cluster changes in the doc's blocks.
#[derive(Debug, Clone)]
pub(crate) struct Scale<'a> {
    /// Tasks of the array (the doc's 16).
    pub(crate) tasks: u32,
    /// The task the rerun block reruns (the doc's 7).
    pub(crate) failed_task: u32,
    /// The results folder (the doc's `/shared/results`).
    pub(crate) results: &'a str,
}

impl Route {
    /// Reads the route from the text of [`DOC`].
    pub(crate) fn from_doc(doc: &str) -> Result<Self> {
        let start = doc
            .find(SECTION)
            .with_context(|| format!("{DOC} has no section {SECTION:?}"))?;
        let rest = &doc[start + SECTION.len()..];
        let section = &rest[..rest.find("\n## ").unwrap_or(rest.len())];
        let label = section
            .find(SCRIPT_LABEL)
            .with_context(|| format!("{DOC}, {SECTION:?}: no line {SCRIPT_LABEL:?}"))?;
        let blocks = bash_blocks(&section[label..])?;
        let [script, submit, rerun] = <[String; 3]>::try_from(blocks).map_err(|b| {
            anyhow::anyhow!(
                "{DOC}, {SECTION:?}: expected three ```bash blocks from {SCRIPT_LABEL:?} on \
                 (the job script, the submission, the rerun of a failed task), found {}",
                b.len()
            )
        })?;
        ensure!(
            script.starts_with("#!/bin/bash\n"),
            "{DOC}: the block after {SCRIPT_LABEL:?} is not a bash script"
        );
        Ok(Self {
            script,
            submit,
            rerun,
        })
    }

    /// The blocks with the doc's cluster-sized numbers and paths replaced by `scale`'s.
    pub(crate) fn scaled(&self, scale: &Scale<'_>) -> Result<Self> {
        let tasks = scale.tasks;
        let script = replace_all(
            "table1.sbatch",
            &self.script,
            &[
                ("--array=1-16", &format!("--array=1-{tasks}")),
                ("}/16\"", &format!("}}/{tasks}\"")),
                // One core a task, so that the one node runs two tasks at once.
                ("--cpus-per-task=8", "--cpus-per-task=1"),
                (DOC_RESULTS, scale.results),
            ],
        )?;
        let submit = replace_all(
            "the submission",
            &self.submit,
            &[(DOC_RESULTS, scale.results)],
        )?;
        let rerun = replace_all(
            "the rerun",
            &self.rerun,
            &[
                ("--array=7", &format!("--array={}", scale.failed_task)),
                (DOC_RESULTS, scale.results),
            ],
        )?;
        Ok(Self {
            script,
            submit,
            rerun,
        })
    }
}

/// The bodies of the ```bash fenced blocks of `text`, in order.
fn bash_blocks(text: &str) -> Result<Vec<String>> {
    let mut blocks = Vec::new();
    let mut lines = text.lines();
    while let Some(line) = lines.next() {
        if line.trim_end() != "```bash" {
            continue;
        }
        let mut body = String::new();
        loop {
            let Some(line) = lines.next() else {
                bail!("{DOC}: a ```bash block is not closed")
            };
            if line.trim_end() == "```" {
                break;
            }
            body.push_str(line);
            body.push('\n');
        }
        blocks.push(body);
    }
    Ok(blocks)
}

/// `text` with every `(from, to)` replaced; each `from` must occur in it.
fn replace_all(block: &str, text: &str, pairs: &[(&str, &str)]) -> Result<String> {
    let mut out = text.to_owned();
    for (from, to) in pairs {
        ensure!(
            out.contains(from),
            "{DOC}: {block} no longer holds {from:?}, which the slurm check replaces for its \
             one-node cluster; update xtask/src/slurm/route.rs with the doc"
        );
        out = out.replace(from, to);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const PAGE: &str = "# Page\n\n## A Slurm job array\n\n`table1.sbatch`:\n\n```bash\n\
        #!/bin/bash\n#SBATCH --array=1-16\n#SBATCH --cpus-per-task=8\n\
        seek run c.toml --out /shared/results --shard \"${SLURM_ARRAY_TASK_ID}/16\"\n```\n\n\
        Submit:\n\n```bash\narray=$(sbatch --parsable table1.sbatch)\n\
        merge=$(sbatch --parsable --wrap \"seek merge /shared/results/t\")\n```\n\n\
        Rerun:\n\n```bash\nscancel \"${merge}\"\nrerun=$(sbatch --parsable --array=7 table1.sbatch)\n\
        merge=$(sbatch --parsable --wrap \"seek merge /shared/results/t\")\n```\n\n\
        ## Later\n\n```bash\nnot part of the route\n```\n";

    #[test]
    fn the_three_blocks_are_read_in_order_and_scaled() {
        let route = Route::from_doc(PAGE).unwrap();
        assert_eq!(
            route.submit,
            "array=$(sbatch --parsable table1.sbatch)\n\
             merge=$(sbatch --parsable --wrap \"seek merge /shared/results/t\")\n"
        );
        let scaled = route
            .scaled(&Scale {
                tasks: 4,
                failed_task: 3,
                results: "/tmp/r",
            })
            .unwrap();
        assert_eq!(
            scaled.script,
            "#!/bin/bash\n#SBATCH --array=1-4\n#SBATCH --cpus-per-task=1\n\
             seek run c.toml --out /tmp/r --shard \"${SLURM_ARRAY_TASK_ID}/4\"\n"
        );
        assert_eq!(
            scaled.rerun,
            "scancel \"${merge}\"\nrerun=$(sbatch --parsable --array=3 table1.sbatch)\n\
             merge=$(sbatch --parsable --wrap \"seek merge /tmp/r/t\")\n"
        );
    }

    #[test]
    fn a_doc_that_drifted_from_the_replacements_is_refused() {
        let changed = PAGE.replace("--array=1-16", "--array=1-32");
        let err = Route::from_doc(&changed)
            .unwrap()
            .scaled(&Scale {
                tasks: 4,
                failed_task: 3,
                results: "/tmp/r",
            })
            .unwrap_err();
        assert!(err.to_string().contains("\"--array=1-16\""), "{err}");
    }

    #[test]
    fn a_missing_block_is_refused() {
        let short = PAGE
            .replace("Rerun:", "")
            .replacen("```bash\nscancel", "```text\nscancel", 1);
        let err = Route::from_doc(&short).unwrap_err();
        assert!(err.to_string().contains("found 2"), "{err}");
    }

    #[test]
    fn the_committed_doc_holds_the_route() {
        let doc = std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("..")
                .join(DOC),
        )
        .unwrap();
        let route = Route::from_doc(&doc).unwrap();
        route
            .scaled(&Scale {
                tasks: 4,
                failed_task: 3,
                results: "/tmp/r",
            })
            .unwrap();
        assert!(route.submit.contains("mkdir -p logs"), "{}", route.submit);
    }
}
