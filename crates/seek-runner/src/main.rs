//! `seek`: the command line of [`seek_runner::cli`] with the workspace's own fields,
//! sensors, reward terms and policies.

use std::process::ExitCode;

use seek_runner::Registry;

fn main() -> ExitCode {
    seek_runner::cli::main(Registry::standard())
}
