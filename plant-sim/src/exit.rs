//! How the command-line tools end: the report on stdout and exit 0, or one line
//! `error: ...` (the whole cause chain, joined) on stderr and exit 1.

use std::process::ExitCode;

/// Prints the outcome of a command and gives the process exit code.
pub fn finish(result: anyhow::Result<String>) -> ExitCode {
    match result {
        Ok(text) => {
            print!("{text}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            let chain: Vec<String> = e.chain().map(ToString::to_string).collect();
            eprintln!("error: {}", chain.join(": ").replace('\n', " "));
            ExitCode::FAILURE
        }
    }
}
