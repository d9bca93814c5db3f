//! Fabrics in physical units, mapped to the springs of a cloth at any resolution.
//!
//! A fabric is given as a sheet: areal density ρ (kg/m²), stretch stiffness S and shear
//! stiffness G (N/m: the modulus times the thickness, the force per unit width per unit
//! strain), bending stiffness B (N·m: moment per unit width per unit curvature), and a
//! damping time β (s): each spring's damping is β times its stiffness (stiffness-proportional,
//! Rayleigh damping), so the sheet's internal friction does not depend on the resolution either.
//!
//! **Stretch and shear.** On a grid of cells dx × dy, the small-strain energy density of
//! structural springs k_s (along rows and columns), shear springs k_d (both diagonals, length
//! L = √(dx² + dy²)) and bending springs k_b (two cells long) is that of an orthotropic sheet
//! with (summing ½ k (strain · length)² over the springs per unit area)
//!
//!   C₁₁ = k_s dx/dy + 2 k_d dx³/(dy L²) + 4 k_b dx/dy,   C₆₆ = G = 2 k_d dx dy / L²
//!
//! (C₂₂ likewise with dx and dy exchanged), so k_d = G L² / (2 dx dy) and
//! k_s = (S − 2 k_d dx³/(dy L²) − 4 k_b dx/dy) dy/dx — on square cells k_d = G and
//! k_s = S − G − 4 k_b, independent of the spacing: the same fabric stretches alike at any
//! resolution. (A spring lattice forces C₁₂ = C₆₆, Poisson's ratio G/(S − G), which is small
//! for woven fabrics.) One structural material serves rows and columns, so rectangular cells
//! take the mean of the two.
//!
//! **Bending.** A bending spring over two cells resists curvature κ only through the shortening
//! of its chord, ε = −(aκ)²/6 for cells of length a, so its energy k_b a⁶ κ⁴ / 18 is quartic in
//! κ where the sheet's, ½ B κ², is quadratic: no stiffness matches at every curvature. The
//! springs are matched at the fabric's own bending curvature κ_b = 1/l_b, where
//! l_b = (B / (ρ g))^{1/3} is the bending length (Peirce 1930) — the radius of the folds a
//! hanging fabric makes under its weight: k_b = 9 B dx dy / (a⁶ κ_b²). They stiffen as a⁻⁴ as
//! the grid refines, so that folds of the bending length cost the same energy at any
//! resolution.
//!
//! **Values.** Representative values for apparel fabrics, from the ranges measured with the
//! Kawabata evaluation system (KES-F: bending rigidity B in gf·cm²/cm = 9.81 × 10⁻⁶ N·m,
//! shear rigidity G in gf/(cm·°) = 56.2 N/m; Kawabata 1980, "The standardization and
//! analysis of hand evaluation"; Hu 2004, "Structure and mechanics of woven fabrics", ch. 3–6)
//! and the stretch stiffnesses of the woven fabrics measured by Wang, O'Brien & Ramamoorthi
//! 2011 ("Data-driven elastic models for cloth", their fabrics' initial slopes, a few hundred
//! to a few thousand N/m); leather and a 1 mm natural-rubber sheet from their bulk moduli
//! (rubber: E ≈ 1.5 MPa, G = E/3, ρ = 930 kg/m³; Gent 2012, "Engineering with rubber"). They
//! are typical, not the measurement of one cloth; every key can be given instead.

use glam::Vec2;

use crate::spring::{Material, Materials};

/// A fabric in sheet units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fabric {
    /// Name in scene files and the panel.
    pub name: &'static str,
    /// Areal density, kg/m².
    pub density: f32,
    /// Stretch stiffness S, N/m.
    pub stretch: f32,
    /// Shear stiffness G, N/m.
    pub shear: f32,
    /// Bending stiffness B, N·m.
    pub bending: f32,
    /// Damping time β, s: each spring's damping is β × its stiffness.
    pub damping: f32,
}

/// The built-in fabrics.
pub const FABRICS: [Fabric; 7] = [
    Fabric { name: "cotton", density: 0.15, stretch: 3000.0, shear: 30.0, bending: 1.0e-5, damping: 2.0e-4 },
    Fabric { name: "silk", density: 0.05, stretch: 1500.0, shear: 12.0, bending: 1.5e-6, damping: 1.0e-4 },
    Fabric { name: "denim", density: 0.40, stretch: 8000.0, shear: 120.0, bending: 8.0e-5, damping: 2.0e-4 },
    Fabric { name: "leather", density: 0.90, stretch: 20000.0, shear: 2000.0, bending: 1.0e-3, damping: 5.0e-4 },
    Fabric { name: "wool", density: 0.25, stretch: 1500.0, shear: 35.0, bending: 1.2e-5, damping: 3.0e-4 },
    Fabric { name: "polyester", density: 0.12, stretch: 4000.0, shear: 25.0, bending: 6.0e-6, damping: 1.0e-4 },
    Fabric { name: "rubber-sheet", density: 0.93, stretch: 1500.0, shear: 500.0, bending: 1.7e-4, damping: 2.0e-4 },
];

impl Fabric {
    /// The built-in fabric called `name`.
    pub fn named(name: &str) -> Option<Fabric> {
        FABRICS.iter().copied().find(|f| f.name == name)
    }

    /// The names of the built-in fabrics, for messages.
    pub fn names() -> Vec<&'static str> {
        FABRICS.iter().map(|f| f.name).collect()
    }

    /// Bending length l_b = (B / (ρ g))^{1/3}, m.
    pub fn bending_length(&self, gravity: f32) -> f32 {
        (self.bending / (self.density * gravity.max(1e-6))).cbrt()
    }

    /// Spring materials for cells of `spacing` (dx, dy) m under gravity `gravity` (m/s²):
    /// see the module documentation.
    pub fn materials(&self, spacing: Vec2, gravity: f32) -> Materials {
        let (dx, dy) = (spacing.x.max(1e-6), spacing.y.max(1e-6));
        let l2 = dx * dx + dy * dy;
        let shear = self.shear * l2 / (2.0 * dx * dy);
        let curvature = 1.0 / self.bending_length(gravity);
        // Bending springs along rows (length 2 dx) and along columns (2 dy), averaged.
        let bend = |a: f32| 9.0 * self.bending * dx * dy / (a.powi(6) * curvature * curvature);
        let bending = 0.5 * (bend(dx) + bend(dy));
        let along = |d: f32, e: f32| (self.stretch - 2.0 * shear * d.powi(3) / (e * l2) - 4.0 * bending * d / e) * e / d;
        // At least a tenth of S: a fabric whose shear or bending stiffness exceeds its stretch
        // stiffness would otherwise ask for negative structural springs.
        let structural = (0.5 * (along(dx, dy) + along(dy, dx))).max(0.1 * self.stretch);
        let material = |k: f32| Material { stiffness: k, damping: self.damping * k };
        Materials { structural: material(structural), shear: material(shear), bending: material(bending) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_cells_give_resolution_independent_stretch_and_shear() {
        for fabric in FABRICS {
            let coarse = fabric.materials(Vec2::splat(1.0 / 31.0), 9.81);
            let fine = fabric.materials(Vec2::splat(1.0 / 63.0), 9.81);
            assert!((coarse.shear.stiffness - fabric.shear).abs() < 1e-3 * fabric.shear, "{}", fabric.name);
            // S = k_s + k_d + 4 k_b on square cells.
            for m in [coarse, fine] {
                let s = m.structural.stiffness + m.shear.stiffness + 4.0 * m.bending.stiffness;
                assert!(
                    (s - fabric.stretch).abs() < 1e-3 * fabric.stretch || m.structural.stiffness == 0.1 * fabric.stretch,
                    "{}: {s}",
                    fabric.name
                );
            }
            // Bending springs stiffen as a⁻⁴: 63/31 to the fourth.
            let ratio = fine.bending.stiffness / coarse.bending.stiffness;
            assert!((ratio - (63.0f32 / 31.0).powi(4)).abs() < 1e-2 * ratio, "{}: {ratio}", fabric.name);
        }
    }

    #[test]
    fn bending_springs_store_the_sheet_energy_at_the_bending_curvature() {
        let fabric = Fabric::named("cotton").unwrap();
        let a = 0.02;
        let m = fabric.materials(Vec2::splat(a), 9.81);
        let kappa = 1.0 / fabric.bending_length(9.81);
        // One bending spring per cell area along each direction: k_b a⁶ κ⁴ / 18 / a².
        let springs = m.bending.stiffness * a.powi(6) * kappa.powi(4) / 18.0 / (a * a);
        let sheet = 0.5 * fabric.bending * kappa * kappa;
        assert!((springs - sheet).abs() < 1e-3 * sheet, "{springs} vs {sheet}");
    }
}
