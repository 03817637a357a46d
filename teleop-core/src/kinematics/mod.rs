//! Kinematics of both arms: the master of the paper's Table 1 and the Chula III slave.

pub mod dh;
