//! Reader for LIGGGHTS `dump custom` files.
