//! Arbitrary triangle meshes.

use std::collections::HashMap;

use glam::{Vec2, Vec3};

use super::{Blueprint, BuildError, MAX_PARTICLES, count, positive};
use crate::model::{Model, Topology};
use crate::spring::{Spring, SpringKind};

/// A triangle mesh to simulate as cloth.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct MeshSpec {
    /// Vertex positions, m.
    pub positions: Vec<Vec3>,
    /// Triangles as vertex index triples.
    pub triangles: Vec<[u32; 3]>,
    /// Texture coordinates, one per vertex; empty to project onto the bounding box's xy.
    pub uv: Vec<Vec2>,
    /// Total mass, kg, spread by area ([`super::lumping::by_triangle_area`]).
    pub mass: f32,
}

impl MeshSpec {
    /// Builds the cloth: a structural spring along every edge and a bending spring across every
    /// interior edge, joining the two vertices opposite it.
    pub fn build(&self) -> Result<Blueprint, BuildError> {
        let n = count("mesh vertices", self.positions.len(), 3, MAX_PARTICLES)?;
        count("mesh triangles", self.triangles.len(), 1, 2 * MAX_PARTICLES)?;
        let mass = positive("mesh mass", self.mass)?;
        if self.positions.iter().any(|p| !p.is_finite()) {
            return Err(BuildError::NonFinite("mesh positions"));
        }
        if !self.uv.is_empty() && self.uv.len() != n {
            return Err(BuildError::CountOutOfRange { what: "mesh texture coordinates", min: n, max: n, got: self.uv.len() });
        }
        self.check_triangles()?;
        let springs = mesh_springs(&self.positions, &self.triangles);
        let uv = if self.uv.is_empty() { planar_uv(&self.positions) } else { self.uv.clone() };
        let masses = super::lumping::by_triangle_area(&self.positions, &self.triangles, mass);
        let model = Model::new(masses, uv, springs, self.triangles.clone(), self.positions.clone(), Topology::Mesh);
        Ok(Blueprint { model, positions: self.positions.clone() })
    }

    fn check_triangles(&self) -> Result<(), BuildError> {
        let n = self.positions.len();
        for (t, tri) in self.triangles.iter().enumerate() {
            if let Some(&bad) = tri.iter().find(|&&i| i as usize >= n) {
                return Err(BuildError::IndexOutOfRange { what: "mesh triangle", index: bad as usize, count: n });
            }
            let [a, b, c] = tri.map(|i| self.positions[i as usize]);
            if tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] || (b - a).cross(c - a).length_squared() == 0.0 {
                return Err(BuildError::DegenerateTriangle(t));
            }
        }
        Ok(())
    }
}

fn mesh_springs(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Spring> {
    // Edge (low, high) -> vertices opposite it.
    let mut edges: HashMap<(u32, u32), Vec<u32>> = HashMap::new();
    let mut order = Vec::new();
    for tri in triangles {
        for k in 0..3 {
            let (a, b, opposite) = (tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]);
            let key = (a.min(b), a.max(b));
            let entry = edges.entry(key).or_default();
            if entry.is_empty() {
                order.push(key);
            }
            entry.push(opposite);
        }
    }
    let spring = |a: u32, b: u32, kind| Spring { a, b, rest: positions[a as usize].distance(positions[b as usize]), kind };
    let mut springs: Vec<Spring> = order.iter().map(|&(a, b)| spring(a, b, SpringKind::Structural)).collect();
    for key in &order {
        if let [c, d] = edges[key][..]
            && c != d
        {
            springs.push(spring(c, d, SpringKind::Bending));
        }
    }
    springs
}

fn planar_uv(positions: &[Vec3]) -> Vec<Vec2> {
    let (lo, hi) = positions.iter().fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), &p| (lo.min(p), hi.max(p)));
    let extent = (hi - lo).max(Vec3::splat(1e-9));
    positions.iter().map(|p| Vec2::new((p.x - lo.x) / extent.x, (hi.y - p.y) / extent.y)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad() -> MeshSpec {
        MeshSpec {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            uv: Vec::new(),
            mass: 1.0,
        }
    }

    #[test]
    fn mesh_gets_edge_springs_and_one_bending_spring_per_interior_edge() {
        let b = quad().build().unwrap();
        assert_eq!(b.model.spring_count(SpringKind::Structural), 5);
        assert_eq!(b.model.spring_count(SpringKind::Bending), 1);
        let bend = b.model.springs.iter().find(|s| s.kind == SpringKind::Bending).unwrap();
        assert_eq!((bend.a.min(bend.b), bend.a.max(bend.b)), (1, 3));
    }

    #[test]
    fn bad_mesh_indices_and_degenerate_triangles_are_refused() {
        let mut m = quad();
        m.triangles.push([0, 1, 9]);
        assert!(matches!(m.build(), Err(BuildError::IndexOutOfRange { index: 9, .. })));
        let mut m = quad();
        m.triangles.push([0, 0, 1]);
        assert!(matches!(m.build(), Err(BuildError::DegenerateTriangle(2))));
    }
}
