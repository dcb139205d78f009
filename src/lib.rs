//! Umbrella crate: re-exports the workspace crates for the integration tests and benches.
pub use granalign_engine as engine;
pub use granalign_model as model;
pub use granalign_scenarios as scenarios;
