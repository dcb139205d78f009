//! `granalign liggghts-deck`: write a LIGGGHTS input deck for a scene.
use crate::scene::{Scene, SceneError};
use std::path::Path;

pub fn write_deck(_scene: &Scene, _out: &Path) -> Result<(), SceneError> {
    Err(SceneError("liggghts-deck: not implemented yet".into()))
}
