//! The `granalign` command: all logic lives in `granalign_scenarios::cli`.
fn main() -> std::process::ExitCode {
    granalign_scenarios::cli::main()
}
