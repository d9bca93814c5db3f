//! Linear algebra for the implicit integrator: a block-sparse symmetric system and a
//! block-Jacobi preconditioned conjugate gradient solver.

pub mod block_system;
pub mod cg;

pub use block_system::{BlockSystem, Row};
pub use cg::{CgResult, CgWorkspace};
