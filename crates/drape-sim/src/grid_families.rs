//! A grid's springs as *families* of equal offset, for the struct-of-arrays fast paths.
//!
//! On a regular grid every spring joins (r, c) to (r + dr, c + dc) for one of the offsets
//! (0, 1), (1, 0), (1, ±1) (structural and shear) and (0, 2), (2, 0) (bending). Grouping them
//! by kind and offset makes every family a set of springs a → a + offset for a running over
//! contiguous stretches of each row, which the XPBD grid sweep and the grid force pass turn
//! into straight loops over `f32` slices that the compiler vectorises.

use crate::model::{Model, Topology};
use crate::spring::SpringKind;

/// Most families a grid can have: six offsets, three kinds.
pub const MAX_FAMILIES: usize = 18;

/// The families of a grid's springs.
#[derive(Clone, Debug, Default)]
pub struct GridFamilies {
    /// Particles per row.
    pub columns: usize,
    /// Rows.
    pub rows: usize,
    /// One entry per (kind, offset) present.
    pub families: Vec<Family>,
    /// Runs of consecutive families with the same row offset dr (as dr and the families), in
    /// the order of the model's springs.
    pub groups: Vec<(usize, Vec<usize>)>,
}

/// Springs (r, c) – (r + dr, c + dc) for every r, c where both ends exist.
#[derive(Clone, Debug)]
pub struct Family {
    /// Material of the family.
    pub kind: SpringKind,
    /// Row offset, ≥ 0.
    pub dr: usize,
    /// Column offset (−1 only with dr = 1).
    pub dc: isize,
    /// Rest length of the spring whose first particle is a (indexed by a; NaN where none).
    pub rest: Vec<f32>,
}

impl Family {
    /// Index offset from a spring's first particle to its second.
    pub fn offset(&self, columns: usize) -> usize {
        ((self.dr * columns) as isize + self.dc) as usize
    }

    /// The first particles of the family's springs in row r: `start..start + len`.
    pub fn row_span(&self, r: usize, columns: usize) -> (usize, usize) {
        let (c0, c1) = if self.dc < 0 { (self.dc.unsigned_abs(), columns) } else { (0, columns - self.dc as usize) };
        (r * columns + c0, c1 - c0)
    }

    /// Rows that hold springs of this family.
    pub fn row_count(&self, rows: usize) -> usize {
        rows - self.dr.min(rows)
    }
}

impl GridFamilies {
    /// The families of `model`'s springs, or `None` unless they are exactly complete grid
    /// families (a mesh, a rope, or springs added or removed by hand take the generic paths).
    pub fn detect(model: &Model) -> Option<GridFamilies> {
        let Topology::Grid { columns, rows } = model.topology else { return None };
        let n = columns * rows;
        if model.particle_count() != n {
            return None;
        }
        let mut families: Vec<Family> = Vec::new();
        let mut counts: Vec<usize> = Vec::new();
        for s in &model.springs {
            let (a, b) = (s.a.min(s.b) as usize, s.a.max(s.b) as usize);
            let (ra, ca, rb, cb) = (a / columns, a % columns, b / columns, b % columns);
            let (dr, dc) = (rb - ra, cb as isize - ca as isize);
            if !matches!((dr, dc), (0, 1) | (0, 2) | (1, 0) | (2, 0) | (1, 1) | (1, -1)) {
                return None;
            }
            let f = match families.iter().position(|f| f.kind == s.kind && f.dr == dr && f.dc == dc) {
                Some(f) => f,
                None => {
                    families.push(Family { kind: s.kind, dr, dc, rest: vec![f32::NAN; n] });
                    counts.push(0);
                    families.len() - 1
                }
            };
            if !families[f].rest[a].is_nan() {
                return None; // a duplicate spring
            }
            families[f].rest[a] = s.rest;
            counts[f] += 1;
        }
        let complete = families.iter().zip(&counts).all(|(f, &count)| count == f.row_count(rows) * (columns - f.dc.unsigned_abs()));
        let mut groups: Vec<(usize, Vec<usize>)> = Vec::new();
        for (f, family) in families.iter().enumerate() {
            match groups.last_mut() {
                Some((dr, members)) if *dr == family.dr => members.push(f),
                _ => groups.push((family.dr, vec![f])),
            }
        }
        (complete && families.len() <= MAX_FAMILIES).then_some(GridFamilies { columns, rows, families, groups })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::{GridSpec, MeshSpec};

    #[test]
    fn grids_are_detected_and_meshes_are_not() {
        let grid = GridSpec { columns: 7, rows: 5, ..GridSpec::default() }.build().unwrap();
        let families = GridFamilies::detect(&grid.model).expect("a grid's springs form the six families");
        assert_eq!(families.families.len(), 6);
        let springs: usize = families.families.iter().map(|f| f.rest.iter().filter(|r| !r.is_nan()).count()).sum();
        assert_eq!(springs, grid.model.springs.len());
        let mesh = MeshSpec { positions: grid.positions.clone(), triangles: grid.model.triangles.clone(), uv: Vec::new(), mass: 1.0 };
        assert!(GridFamilies::detect(&mesh.build().unwrap().model).is_none());
        let mut missing = grid.model.clone();
        missing.springs.pop();
        assert!(GridFamilies::detect(&missing).is_none(), "an incomplete family falls back to the generic paths");
    }

    #[test]
    fn row_spans_cover_exactly_the_family() {
        let grid = GridSpec { columns: 6, rows: 4, ..GridSpec::default() }.build().unwrap();
        let families = GridFamilies::detect(&grid.model).unwrap();
        for f in &families.families {
            let mut starts = Vec::new();
            for r in 0..f.row_count(4) {
                let (start, len) = f.row_span(r, 6);
                starts.extend(start..start + len);
            }
            let expected: Vec<usize> = (0..24).filter(|&a| !f.rest[a].is_nan()).collect();
            assert_eq!(starts, expected, "{:?} {} {}", f.kind, f.dr, f.dc);
        }
    }
}
