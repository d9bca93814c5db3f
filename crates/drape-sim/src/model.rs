//! The model: what stays fixed while stepping (masses, connectivity, materials, environment).

use glam::{Vec2, Vec3};

use crate::colouring::Colouring;
use crate::environment::Environment;
use crate::incidence::Incidence;
use crate::spring::{Materials, Spring, SpringKind};
use crate::tethers::Tethers;

/// A model's particle count, spring count and topology ([`Model::layout`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Layout {
    /// Particles.
    pub particles: usize,
    /// Springs.
    pub springs: usize,
    /// How the particles were laid out.
    pub topology: Topology,
}

/// How the particles were laid out; pin choices are resolved against it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Topology {
    /// A rectangular grid, `columns` particles per row, row 0 "upper"; index = row × columns + column.
    Grid {
        /// Particles per row.
        columns: usize,
        /// Number of rows.
        rows: usize,
    },
    /// A chain of particles 0..n.
    Rope,
    /// An arbitrary triangle mesh.
    Mesh,
}

/// Masses, fixed flags, springs, triangles, materials and surroundings of one cloth.
///
/// Units are SI (kg, m, s), y is up. Fields are public for reading; change materials and
/// environment freely between steps, but change fixed flags through
/// [`crate::Simulation::set_pins`] so that pins and targets stay consistent.
#[derive(Clone, Debug)]
pub struct Model {
    /// Particle masses, kg.
    pub mass: Vec<f32>,
    /// Inverse masses, 1/kg; 0 for fixed particles.
    pub inv_mass: Vec<f32>,
    /// Fixed particles ignore forces; only controls move them.
    pub fixed: Vec<bool>,
    /// Texture coordinate of each particle.
    pub uv: Vec<Vec2>,
    /// The spring-dampers.
    pub springs: Vec<Spring>,
    /// Triangles as particle index triples, counter-clockwise seen from the front.
    pub triangles: Vec<[u32; 3]>,
    /// One material per spring kind.
    pub materials: Materials,
    /// Gravity, air and colliders.
    pub environment: Environment,
    /// Layout the particles came from.
    pub topology: Topology,
    /// The rest shape: where the particles sit with every spring at its rest length (a grid
    /// or a mesh as built, a rope straight). Solvers that coarsen the cloth read rest lengths
    /// of coarse springs from it.
    pub rest: Vec<Vec3>,
    spring_incidence: Incidence,
    triangle_incidence: Incidence,
    colouring: Colouring,
    tethers: Tethers,
}

impl Model {
    /// Assembles a model; every particle starts free. Indices must be in range and `rest` must
    /// hold one position per particle (builders check).
    ///
    /// Springs are stored sorted by colour (see [`Colouring`]), so that each colour is a
    /// contiguous run that solvers sweep with perfect locality; within a colour the builder's
    /// order is kept.
    pub fn new(mass: Vec<f32>, uv: Vec<Vec2>, springs: Vec<Spring>, triangles: Vec<[u32; 3]>, rest: Vec<Vec3>, topology: Topology) -> Self {
        let n = mass.len();
        let inv_mass = mass.iter().map(|&m| 1.0 / m).collect();
        let by_colour = Colouring::greedy(n, &springs);
        let springs: Vec<Spring> = by_colour.order.iter().map(|&i| springs[i as usize]).collect();
        let colouring = by_colour.sorted();
        let spring_incidence = Incidence::build(n, springs.iter().map(|s| [s.a, s.b]));
        let triangle_incidence = Incidence::build(n, triangles.iter().copied());
        Model {
            mass,
            inv_mass,
            fixed: vec![false; n],
            uv,
            springs,
            triangles,
            materials: Materials::default(),
            environment: Environment::default(),
            topology,
            rest,
            spring_incidence,
            triangle_incidence,
            colouring,
            tethers: Tethers::default(),
        }
    }

    /// Number of particles.
    pub fn particle_count(&self) -> usize {
        self.mass.len()
    }

    /// Total mass, kg.
    pub fn total_mass(&self) -> f32 {
        self.mass.iter().sum()
    }

    /// Marks exactly `indices` as fixed (inverse mass 0), every other particle as free, and
    /// rebuilds the tethers from the rest shape `rest` and the positions `now` (see
    /// [`Tethers::build`]).
    pub(crate) fn set_fixed(&mut self, indices: &[u32], rest: &[Vec3], now: &[Vec3]) {
        self.fixed.fill(false);
        for &i in indices {
            self.fixed[i as usize] = true;
        }
        for (i, w) in self.inv_mass.iter_mut().enumerate() {
            *w = if self.fixed[i] { 0.0 } else { 1.0 / self.mass[i] };
        }
        self.tethers = Tethers::build(self, rest, now);
    }

    /// What solvers' layout-dependent data (a grid's spring families, the shortest spring)
    /// is built for: when it changes, they build it again.
    pub fn layout(&self) -> Layout {
        Layout { particles: self.particle_count(), springs: self.springs.len(), topology: self.topology }
    }

    /// Long-range attachments of the free particles to the fixed ones.
    pub fn tethers(&self) -> &Tethers {
        &self.tethers
    }

    /// Indices of the fixed particles, ascending.
    pub fn fixed_indices(&self) -> Vec<u32> {
        (0..self.particle_count() as u32).filter(|&i| self.fixed[i as usize]).collect()
    }

    /// Springs touching each particle.
    pub fn spring_incidence(&self) -> &Incidence {
        &self.spring_incidence
    }

    /// Triangles touching each particle.
    pub fn triangle_incidence(&self) -> &Incidence {
        &self.triangle_incidence
    }

    /// Springs grouped into independent sets.
    pub fn colouring(&self) -> &Colouring {
        &self.colouring
    }

    /// Number of springs of `kind`.
    pub fn spring_count(&self, kind: SpringKind) -> usize {
        self.springs.iter().filter(|s| s.kind == kind).count()
    }
}
