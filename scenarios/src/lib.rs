//! Scene files, presets, scenario builders and the command line.
pub mod bench;
pub mod checkpoint;
pub mod cli;
pub mod error;
pub mod liggghts;
pub mod observe_shear;
pub mod outdir;
pub mod progress;
pub mod run;
pub mod scene;
pub mod shear;
pub mod shear_run;
pub mod steady;
pub mod validate;
pub mod vtk;
