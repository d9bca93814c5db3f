//! Rectangular grids.

use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

use super::{Blueprint, BuildError, MAX_PARTICLES, count, finite, positive};
use crate::model::{Model, Topology};
use crate::spring::{Spring, SpringKind};

/// The plane a grid is laid out in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Plane {
    /// Vertical, facing +z: columns along +x, row 0 on top, rows going down.
    Xy,
    /// Horizontal, facing +y: columns along +x, row 0 at the smallest z.
    Xz,
}

/// A `columns × rows` grid of particles spanning `size` metres, centred at `center`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridSpec {
    /// Width (along the columns) and height (along the rows), m.
    pub size: Vec2,
    /// Particles per row.
    pub columns: usize,
    /// Number of rows.
    pub rows: usize,
    /// Total mass, kg, spread by area ([`super::lumping::by_quad_area`]).
    pub mass: f32,
    /// Centre of the grid, m.
    pub center: Vec3,
    /// Orientation.
    pub plane: Plane,
}

impl Default for GridSpec {
    fn default() -> Self {
        GridSpec { size: Vec2::ONE, columns: 32, rows: 32, mass: 0.2, center: Vec3::new(0.0, 1.5, 0.0), plane: Plane::Xy }
    }
}

impl GridSpec {
    /// Builds the grid: structural springs to the right and down, shear springs across both
    /// diagonals of every quad, bending springs two apart in both directions, and two
    /// triangles per quad with alternating diagonals (counter-clockwise seen from +z for
    /// `Xy`, from +y for `Xz`). Particle index = row × columns + column.
    pub fn build(&self) -> Result<Blueprint, BuildError> {
        let columns = count("grid columns", self.columns, 2, 2048)?;
        let rows = count("grid rows", self.rows, 2, 2048)?;
        count("grid particles", columns * rows, 4, MAX_PARTICLES)?;
        positive("grid width", self.size.x)?;
        positive("grid height", self.size.y)?;
        let mass = positive("cloth mass", self.mass)?;
        finite("grid center", self.center)?;

        let n = columns * rows;
        let mut positions = Vec::with_capacity(n);
        let mut uv = Vec::with_capacity(n);
        for r in 0..rows {
            for c in 0..columns {
                let u = c as f32 / (columns - 1) as f32;
                let v = r as f32 / (rows - 1) as f32;
                let across = (u - 0.5) * self.size.x;
                let along = (v - 0.5) * self.size.y;
                positions.push(match self.plane {
                    Plane::Xy => self.center + Vec3::new(across, -along, 0.0),
                    Plane::Xz => self.center + Vec3::new(across, 0.0, along),
                });
                uv.push(Vec2::new(u, v));
            }
        }
        let springs = grid_springs(columns, rows, &positions);
        let triangles = triangles(columns, rows);
        let masses = super::lumping::by_quad_area(&positions, columns, rows, mass);
        let model = Model::new(masses, uv, springs, triangles, positions.clone(), Topology::Grid { columns, rows });
        Ok(Blueprint { model, positions })
    }
}

/// Springs in families (each family colours with two colours).
fn grid_springs(columns: usize, rows: usize, positions: &[Vec3]) -> Vec<Spring> {
    let id = |r: usize, c: usize| (r * columns + c) as u32;
    let mut springs = Vec::new();
    let mut family = |kind: SpringKind, dr: usize, dc: isize| {
        for r in 0..rows.saturating_sub(dr) {
            for c in 0..columns {
                let c2 = c as isize + dc;
                if c2 < 0 || c2 >= columns as isize {
                    continue;
                }
                let (a, b) = (id(r, c), id(r + dr, c2 as usize));
                let rest = positions[a as usize].distance(positions[b as usize]);
                springs.push(Spring { a, b, rest, kind });
            }
        }
    };
    family(SpringKind::Structural, 0, 1);
    family(SpringKind::Structural, 1, 0);
    family(SpringKind::Shear, 1, 1);
    family(SpringKind::Shear, 1, -1);
    family(SpringKind::Bending, 0, 2);
    family(SpringKind::Bending, 2, 0);
    springs
}

/// The grid's triangles: two per quad, row by row, with alternating diagonals — (p00, p10,
/// p11), (p00, p11, p01) where row + column is even, (p00, p10, p01), (p01, p10, p11) where it
/// is odd (p_rc the quad's corner at row offset r, column offset c).
pub(crate) fn triangles(columns: usize, rows: usize) -> Vec<[u32; 3]> {
    let id = |r: usize, c: usize| (r * columns + c) as u32;
    let mut triangles = Vec::with_capacity(2 * (rows - 1) * (columns - 1));
    for r in 0..rows - 1 {
        for c in 0..columns - 1 {
            let (p00, p01, p10, p11) = (id(r, c), id(r, c + 1), id(r + 1, c), id(r + 1, c + 1));
            if (r + c) % 2 == 0 {
                triangles.push([p00, p10, p11]);
                triangles.push([p00, p11, p01]);
            } else {
                triangles.push([p00, p10, p01]);
                triangles.push([p01, p10, p11]);
            }
        }
    }
    triangles
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_counts_follow_from_the_resolution() {
        let b = GridSpec { columns: 4, rows: 3, ..GridSpec::default() }.build().unwrap();
        let m = &b.model;
        assert_eq!(m.particle_count(), 12);
        assert_eq!(m.spring_count(SpringKind::Structural), 3 * 3 + 2 * 4);
        assert_eq!(m.spring_count(SpringKind::Shear), 2 * 2 * 3);
        assert_eq!(m.spring_count(SpringKind::Bending), 3 * 2 + 4);
        assert_eq!(m.triangles.len(), 2 * 2 * 3);
        assert!((m.total_mass() - 0.2).abs() < 1e-6);
        assert!(m.colouring().colour_count() <= 12, "{} colours", m.colouring().colour_count());
    }

    #[test]
    fn vertical_grid_triangles_face_plus_z_and_horizontal_face_up() {
        for (plane, facing) in [(Plane::Xy, Vec3::Z), (Plane::Xz, Vec3::Y)] {
            let b = GridSpec { columns: 3, rows: 3, plane, ..GridSpec::default() }.build().unwrap();
            for t in &b.model.triangles {
                let [a, c, d] = t.map(|i| b.positions[i as usize]);
                let n = (c - a).cross(d - a).normalize();
                assert!(n.dot(facing) > 0.99, "{plane:?}: {n}");
            }
        }
    }

    #[test]
    fn bad_resolution_and_mass_are_refused() {
        assert!(GridSpec { columns: 1, ..GridSpec::default() }.build().is_err());
        assert!(GridSpec { mass: 0.0, ..GridSpec::default() }.build().is_err());
        assert!(GridSpec { mass: f32::NAN, ..GridSpec::default() }.build().is_err());
        assert!(GridSpec { columns: 100_000, rows: 100_000, ..GridSpec::default() }.build().is_err());
    }
}
