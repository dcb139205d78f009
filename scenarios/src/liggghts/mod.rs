//! LIGGGHTS interop: reading its dumps and logs (and, later, writing decks).
pub mod dump;
pub mod deck;
pub mod shear_box;
