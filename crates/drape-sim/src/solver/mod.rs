//! Linear algebra for the implicit integrators: a block-sparse symmetric system, conjugate
//! gradients, and the multigrid preconditioner for grids and ropes.

pub mod dense;
pub mod diagonal;
pub mod grid_system;
pub mod multigrid;
pub mod operator;
pub mod pcg;
pub mod spring_system;

pub use grid_system::GridSystem;
pub use operator::Operator;
