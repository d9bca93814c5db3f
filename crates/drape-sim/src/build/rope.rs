//! Ropes: 1-D chains.

use glam::{Vec2, Vec3};

use super::{Blueprint, BuildError, count, finite, positive};
use crate::model::{Model, Topology};
use crate::spring::{Spring, SpringKind};

/// A chain of `segments` equal segments of total `length` from `start` to `end`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RopeSpec {
    /// First particle, m.
    pub start: Vec3,
    /// Last particle, m.
    pub end: Vec3,
    /// Number of segments (particles = segments + 1).
    pub segments: usize,
    /// Rest length, m; at least |end − start|. `None` means exactly the span.
    pub length: Option<f32>,
    /// Total mass, kg, spread evenly.
    pub mass: f32,
}

impl Default for RopeSpec {
    fn default() -> Self {
        RopeSpec { start: Vec3::new(-0.5, 1.5, 0.0), end: Vec3::new(0.5, 1.5, 0.0), segments: 32, length: None, mass: 0.1 }
    }
}

impl RopeSpec {
    /// Builds the rope: structural springs between neighbours and bending springs between
    /// particles two apart (rest length of a straight rope). A rope longer than its span
    /// starts as a V sagging (in −y, or −x for a vertical span) between its ends.
    pub fn build(&self) -> Result<Blueprint, BuildError> {
        let segments = count("rope segments", self.segments, 1, 1_000_000)?;
        let mass = positive("rope mass", self.mass)?;
        let (start, end) = (finite("rope start", self.start)?, finite("rope end", self.end)?);
        let span = start.distance(end);
        let length = match self.length {
            Some(l) => positive("rope length", l)?,
            None => positive("rope span", span)?,
        };
        if length < span * (1.0 - 1e-6) {
            return Err(BuildError::RopeTooShort { length, span });
        }
        let positions = v_shape(start, end, length, segments);
        let segment = length / segments as f32;
        let mut springs: Vec<Spring> =
            (0..segments as u32).map(|i| Spring { a: i, b: i + 1, rest: segment, kind: SpringKind::Structural }).collect();
        springs.extend((0..segments.saturating_sub(1) as u32).map(|i| Spring {
            a: i,
            b: i + 2,
            rest: 2.0 * segment,
            kind: SpringKind::Bending,
        }));
        let n = segments + 1;
        let uv = (0..n).map(|i| Vec2::new(i as f32 / segments as f32, 0.5)).collect();
        let masses = super::lumping::by_segment_length(&vec![segment; segments], mass);
        // At rest the rope is straight, from the start towards the end.
        let direction = (end - start).try_normalize().unwrap_or(Vec3::NEG_Y);
        let rest = (0..n).map(|i| start + direction * (segment * i as f32)).collect();
        let model = Model::new(masses, uv, springs, Vec::new(), rest, Topology::Rope);
        Ok(Blueprint { model, positions })
    }
}

/// Points spaced `length / segments` apart along the V of total `length` from `start` to `end`.
fn v_shape(start: Vec3, end: Vec3, length: f32, segments: usize) -> Vec<Vec3> {
    let span = end - start;
    let half_span = 0.5 * span.length();
    let sag = ((0.5 * length).powi(2) - half_span * half_span).max(0.0).sqrt();
    let axis = span.normalize_or_zero();
    let mut down = Vec3::NEG_Y - axis * axis.dot(Vec3::NEG_Y);
    if down.length_squared() < 1e-8 {
        down = Vec3::NEG_X - axis * axis.dot(Vec3::NEG_X);
    }
    let apex = start + 0.5 * span + down.normalize() * sag;
    (0..=segments)
        .map(|i| {
            let s = length * i as f32 / segments as f32;
            if s <= 0.5 * length {
                start.lerp(apex, if length > 0.0 { s / (0.5 * length) } else { 0.0 })
            } else {
                apex.lerp(end, (s - 0.5 * length) / (0.5 * length))
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slack_rope_starts_as_a_v_with_its_rest_length() {
        let spec = RopeSpec { length: Some(1.6), segments: 16, ..RopeSpec::default() };
        let b = spec.build().unwrap();
        let p = &b.positions;
        let total: f32 = p.windows(2).map(|w| w[0].distance(w[1])).sum();
        assert!((total - 1.6).abs() < 1e-4);
        assert!((p[0] - spec.start).length() < 1e-6 && (p[16] - spec.end).length() < 1e-5);
        assert!(p[8].y < 1.5 - 0.5, "midpoint sags: {}", p[8]);
        assert!(RopeSpec { length: Some(0.5), ..RopeSpec::default() }.build().is_err());
    }
}
