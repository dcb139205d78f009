//! `granalign validate`: re-run the LIGGGHTS reference cases in granalign and compare.
use clap::Args;

#[derive(Args, Debug, Clone)]
pub struct ValidateArgs {
    /// Only the fast cases.
    #[arg(long)]
    pub quick: bool,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Also re-run LIGGGHTS (when installed) instead of reading the committed reference data.
    #[arg(long)]
    pub liggghts: bool,
}

/// Returns Ok(true) when every case passes.
pub fn run(_args: &ValidateArgs) -> Result<bool, String> {
    Err("validate: not implemented yet".into())
}
