//! The controller tick.
