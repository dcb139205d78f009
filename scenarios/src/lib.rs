//! Scene files, presets, scenario builders and the command line.
pub mod accuracy;
pub mod bench;
pub mod cli;
pub mod deterministic;
pub mod ensemble;
pub mod error;
pub mod liggghts;
pub mod observe_shear;
pub mod plot;
pub mod progress;
pub mod run;
pub mod scene;
pub mod shear;
pub mod shear_run;
pub mod steady;
pub mod validate;
pub mod vtk;
