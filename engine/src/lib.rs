//! granalign DEM engine.
