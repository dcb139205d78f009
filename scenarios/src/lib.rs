//! Scene files, presets, scenario builders and the command line.
pub mod cli;
pub mod liggghts;
