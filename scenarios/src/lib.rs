//! Scene files, presets, scenario builders and the command line.
pub mod bench;
pub mod bounds;
pub mod child;
pub mod cli;
pub mod error;
pub mod input;
pub mod liggghts;
pub mod observe_shear;
pub mod progress;
pub mod run;
pub mod scene;
pub mod shear;
pub mod shear_run;
pub mod steady;
pub mod validate;
pub mod vtk;
