//! The `seek` command line with `beacon-search`'s additions.

use std::process::ExitCode;

fn main() -> ExitCode {
    seek_runner::cli::main(beacon_search::registry())
}
