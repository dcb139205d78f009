//! Scene files, presets, scenario builders and the command line.
pub mod bench;
pub mod cli;
pub mod error;
pub mod guard;
pub mod liggghts;
pub mod observe_shear;
pub mod plot;
pub mod progress;
pub mod run;
pub mod scene;
pub mod shear;
pub mod shear_run;
pub mod steady;
pub mod stress;
pub mod validate;
pub mod vtk;
