//! What a command's failure was, which decides its exit code.
//!
//! | exit | variant | meaning |
//! |---|---|---|
//! | 0 | | success |
//! | 1 | [`RunError::Failed`] | anything else: an output that could not be written, a child process that failed, a step that failed |
//! | 2 | [`RunError::Input`] | bad input: a scene, option or input file out of its limits (nothing has run) |
//! | 3 | [`RunError::Guard`] | a guard stopped a run that had stopped being physical |
//! | 128 + signal | [`RunError::Interrupted`] | SIGINT (130) or SIGTERM (143) ended the run |
use crate::scene::SceneError;

/// A failed command, by kind. Displayed as its message alone.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A scene, option or input file out of its limits, named with its field and limit.
    #[error("{0}")]
    Input(#[from] SceneError),
    /// A guard stopped the run: the message names the step, the particle, the quantity and the
    /// likely cause.
    #[error("{0}")]
    Guard(String),
    /// A signal ended the run after it saved what it could.
    #[error("{message}")]
    Interrupted { signal: i32, message: String },
    /// Any other failure (writing an output, a child process, a step).
    #[error("{0}")]
    Failed(String),
}

impl RunError {
    /// The process exit code of this failure (the table in the module docs).
    pub fn exit_code(&self) -> u8 {
        match self {
            RunError::Failed(_) => 1,
            RunError::Input(_) => 2,
            RunError::Guard(_) => 3,
            RunError::Interrupted { signal, .. } => (128 + signal.clamp(&1, &127)) as u8,
        }
    }
}

/// Write a command's result to standard output ([`granalign_model::io::write_stdout`]): a closed
/// pipe or a full disk is [`RunError::Failed`] (exit 1) with a one-line message, never a panic or
/// a silent exit 0.
pub fn print(text: &str) -> Result<(), RunError> {
    granalign_model::io::write_stdout(text).map_err(RunError::Failed)
}

/// The error of writing `file`, naming it (exit 1: the input was fine).
pub fn writing(file: &std::path::Path) -> impl Fn(std::io::Error) -> RunError + '_ {
    move |e| RunError::Failed(format!("writing {}: {e}", file.display()))
}
