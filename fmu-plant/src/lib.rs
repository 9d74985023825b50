//! HESS plant.
