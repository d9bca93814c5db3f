//! Writing results to disk.

pub mod atomic;
pub mod obj;
