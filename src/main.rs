//! The `abscomp` command line: thin wrappers over the library, anyhow for the cause chain.

mod cli;

use std::process::ExitCode;

fn main() -> ExitCode {
    cli::main()
}
