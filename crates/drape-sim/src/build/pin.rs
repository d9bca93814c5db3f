//! Which particles are fixed.

use glam::Vec3;
use serde::{Deserialize, Serialize};

use super::BuildError;
use crate::model::Topology;

/// A choice of fixed particles, resolved against the cloth's layout.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PinSpec {
    /// The two ends of row 0 (grid); both ends (rope); the extreme-x vertices of the top (mesh).
    UpperCorners,
    /// All of row 0 (grid); the first particle (rope); every top vertex (mesh).
    UpperEdge,
    /// Nothing fixed: the cloth drops.
    None,
    /// Particle 0.
    First,
    /// The first and last particles (rope); the upper corners otherwise.
    Ends,
    /// Exactly these particles.
    Indices(Vec<u32>),
}

impl PinSpec {
    /// Scene-file name of a named choice (`None` for an explicit list).
    pub fn name(&self) -> Option<&'static str> {
        Some(match self {
            PinSpec::UpperCorners => "upper-corners",
            PinSpec::UpperEdge => "upper-edge",
            PinSpec::None => "none",
            PinSpec::First => "first",
            PinSpec::Ends => "ends",
            PinSpec::Indices(_) => return None,
        })
    }

    /// The named choices, for menus and error messages.
    pub const NAMED: [&'static str; 5] = ["upper-corners", "upper-edge", "none", "first", "ends"];

    /// Parses a named choice.
    pub fn from_name(name: &str) -> Option<PinSpec> {
        [PinSpec::UpperCorners, PinSpec::UpperEdge, PinSpec::None, PinSpec::First, PinSpec::Ends]
            .into_iter()
            .find(|p| p.name() == Some(name))
    }

    /// Sorted, de-duplicated indices of the fixed particles of a cloth with this layout.
    /// Meshes are resolved from `positions` (the "top" is within 1 % of the height of the
    /// highest vertex).
    pub fn resolve(&self, topology: Topology, positions: &[Vec3]) -> Result<Vec<u32>, BuildError> {
        let n = positions.len();
        let last = n.saturating_sub(1) as u32;
        let mut indices = match (self, topology) {
            (PinSpec::None, _) => Vec::new(),
            (PinSpec::First, _) => vec![0],
            (PinSpec::Indices(list), _) => {
                if let Some(&bad) = list.iter().find(|&&i| i as usize >= n) {
                    return Err(BuildError::IndexOutOfRange { what: "pin", index: bad as usize, count: n });
                }
                list.clone()
            }
            (PinSpec::UpperCorners | PinSpec::Ends, Topology::Grid { columns, .. }) => vec![0, columns as u32 - 1],
            (PinSpec::UpperEdge, Topology::Grid { columns, .. }) => (0..columns as u32).collect(),
            (PinSpec::UpperCorners | PinSpec::Ends, Topology::Rope) => vec![0, last],
            (PinSpec::UpperEdge, Topology::Rope) => vec![0],
            (PinSpec::UpperEdge, Topology::Mesh) => top_vertices(positions),
            (PinSpec::UpperCorners | PinSpec::Ends, Topology::Mesh) => {
                let top = top_vertices(positions);
                let by_x = |i: &&u32| positions[**i as usize].x;
                let left = top.iter().min_by(|a, b| by_x(a).total_cmp(&by_x(b)));
                let right = top.iter().max_by(|a, b| by_x(a).total_cmp(&by_x(b)));
                left.into_iter().chain(right).copied().collect()
            }
        };
        indices.sort_unstable();
        indices.dedup();
        Ok(indices)
    }
}

fn top_vertices(positions: &[Vec3]) -> Vec<u32> {
    let (lo, hi) = positions.iter().fold((f32::MAX, f32::MIN), |(lo, hi), p| (lo.min(p.y), hi.max(p.y)));
    let tolerance = 0.01 * (hi - lo).max(1e-6);
    (0..positions.len() as u32).filter(|&i| positions[i as usize].y >= hi - tolerance).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_pins_resolve_to_row_zero() {
        let grid = Topology::Grid { columns: 4, rows: 3 };
        let p = vec![Vec3::ZERO; 12];
        assert_eq!(PinSpec::UpperCorners.resolve(grid, &p).unwrap(), vec![0, 3]);
        assert_eq!(PinSpec::UpperEdge.resolve(grid, &p).unwrap(), vec![0, 1, 2, 3]);
        assert!(PinSpec::None.resolve(grid, &p).unwrap().is_empty());
        assert!(PinSpec::Indices(vec![12]).resolve(grid, &p).is_err());
        assert_eq!(PinSpec::Ends.resolve(Topology::Rope, &p).unwrap(), vec![0, 11]);
    }
}
