//! The kinematic model (Eq. 3 of Nadler, Guillard & Einav 2018).
