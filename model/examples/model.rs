//! Stand-alone front end of the model subcommands, for use before (or without) the main
//! `granalign` binary: `cargo run --release -p granalign-model --example model -- steady --rg 0.6`.
fn main() -> std::process::ExitCode {
    let cmd = match granalign_model::cli::parse_args(std::env::args_os().skip(1)) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("{e}");
            return std::process::ExitCode::from(2);
        }
    };
    match granalign_model::cli::run(&cmd) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
