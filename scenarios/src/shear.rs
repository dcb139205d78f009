//! The paper's simple-shear cell (rough walls at constant pressure, shear reversal).
use serde::{Deserialize, Serialize};

/// `[shear]`: the shear cell of the scene.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ShearSpec {
    /// Relative wall velocity V (m/s); the walls move at +V/2 and -V/2.
    #[serde(default = "default_velocity")]
    pub velocity: f64,
}
fn default_velocity() -> f64 {
    0.5
}
