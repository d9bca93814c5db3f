//! The implicit system of a cloth, in the fastest form its layout allows.

use super::diagonal::Diagonal;
use super::grid_system::{GridSystem, SystemFamily};
use super::multigrid::SystemScale;
use super::spring_system::SpringSystem;
use crate::grid_families::GridFamilies;
use crate::model::{Model, Topology};
use crate::soa::Soa;
use crate::spring::SpringKind;

/// A = inertia · M + damping · D + stiffness · K for a cloth: on a grid (and a rope, a grid of
/// one row) the vectorised [`GridSystem`], elsewhere the generic [`SpringSystem`].
#[derive(Clone, Debug)]
pub enum Operator {
    /// A grid's or a rope's families of springs.
    Grid(GridSystem),
    /// Any springs.
    Springs(SpringSystem),
}

impl Operator {
    /// The system for `model` and its fixed particles.
    pub fn for_model(model: &Model) -> Operator {
        match grid_layout(model) {
            Some((columns, rows, families)) => Operator::Grid(GridSystem::new(columns, rows, families, &model.fixed)),
            None => Operator::Springs(SpringSystem::new(model)),
        }
    }

    /// The diagonal blocks.
    pub fn diagonal(&self) -> &Diagonal {
        match self {
            Operator::Grid(g) => &g.diagonal,
            Operator::Springs(s) => &s.diagonal,
        }
    }

    /// The diagonal blocks, to finish or change.
    pub fn diagonal_mut(&mut self) -> &mut Diagonal {
        match self {
            Operator::Grid(g) => &mut g.diagonal,
            Operator::Springs(s) => &mut s.diagonal,
        }
    }

    /// Linearises the springs at `x` (damping forces at velocities `v`), writing their total
    /// force on each particle into `forces` when given ([`GridSystem::assemble`]).
    pub fn assemble(&mut self, model: &Model, x: &Soa, v: Option<&Soa>, s: SystemScale, forces: Option<&mut Soa>) {
        match self {
            Operator::Grid(g) => g.assemble(x, v, &model.materials, s, forces),
            Operator::Springs(sys) => sys.assemble(model, x, v, s, forces),
        }
    }

    /// y = A x.
    pub fn apply(&self, model: &Model, x: &Soa, y: &mut Soa) {
        match self {
            Operator::Grid(g) => g.apply(x, y),
            Operator::Springs(s) => s.apply(model, x, y),
        }
    }
}

/// A grid's (or a rope's) size and spring families, or `None` for any other layout.
fn grid_layout(model: &Model) -> Option<(usize, usize, Vec<SystemFamily>)> {
    match model.topology {
        Topology::Grid { columns, rows } => {
            let grid = GridFamilies::detect(model)?;
            let families = grid.families.into_iter().map(|f| SystemFamily::new(f.kind, f.dr, f.dc, f.rest, 1.0)).collect();
            Some((columns, rows, families))
        }
        Topology::Rope => {
            let n = model.particle_count();
            let mut rest = [vec![f32::NAN; n], vec![f32::NAN; n]];
            for s in &model.springs {
                let (a, b) = (s.a.min(s.b) as usize, s.a.max(s.b) as usize);
                let k = match (b - a, s.kind) {
                    (1, SpringKind::Structural) => 0,
                    (2, SpringKind::Bending) => 1,
                    _ => return None,
                };
                if !rest[k][a].is_nan() {
                    return None;
                }
                rest[k][a] = s.rest;
            }
            let complete = |k: usize, span: usize| (0..n.saturating_sub(span)).all(|a| !rest[k][a].is_nan());
            if !(complete(0, 1) && complete(1, 2)) {
                return None;
            }
            let [structural, bending] = rest;
            let mut families = vec![SystemFamily::new(SpringKind::Structural, 0, 1, structural, 1.0)];
            if n > 2 {
                families.push(SystemFamily::new(SpringKind::Bending, 0, 2, bending, 1.0));
            }
            Some((n, 1, families))
        }
        Topology::Mesh => None,
    }
}
