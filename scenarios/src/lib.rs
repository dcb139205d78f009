//! Scene files, presets, scenario builders and the command line.
pub mod cli;
pub mod liggghts;
pub mod run;
pub mod scene;
pub mod shear;
pub mod validate;
