//! `gen`: the offline generator's command line (see `docs/cli.md`).

fn main() -> std::process::ExitCode {
    lvgen::cli::main()
}
