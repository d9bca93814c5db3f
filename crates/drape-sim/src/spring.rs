//! Spring-dampers: the three kinds of cloth spring and their per-kind materials.

use serde::{Deserialize, Serialize};

/// The role a spring plays in the cloth (Provot 1995 naming).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SpringKind {
    /// Between grid neighbours (or mesh edges): resists stretch.
    Structural = 0,
    /// Across quad diagonals: resists shear.
    Shear = 1,
    /// Between particles two apart (or across mesh edges): resists bending.
    Bending = 2,
}

impl SpringKind {
    /// All kinds, in index order.
    pub const ALL: [SpringKind; 3] = [SpringKind::Structural, SpringKind::Shear, SpringKind::Bending];

    /// Lower-case name as used in scene files.
    pub fn name(self) -> &'static str {
        match self {
            SpringKind::Structural => "structural",
            SpringKind::Shear => "shear",
            SpringKind::Bending => "bending",
        }
    }
}

/// A spring-damper between particles `a` and `b` with rest length `rest`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spring {
    /// First particle index.
    pub a: u32,
    /// Second particle index.
    pub b: u32,
    /// Rest length L0 in metres.
    pub rest: f32,
    /// Which material applies.
    pub kind: SpringKind,
}

/// Stiffness and damping of one spring kind.
///
/// With d = x_b - x_a, l = |d|, e = d / l and closing speed v_close = (v_a - v_b)·e, the force on
/// `a` is f_a = ks (l - L0) e - kd v_close e and f_b = -f_a.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Material {
    /// Hooke coefficient ks, N/m.
    pub stiffness: f32,
    /// Damping coefficient kd, N s/m.
    pub damping: f32,
}

impl Default for Material {
    /// The brief's values: ks = 486 N/m, kd = 5 N s/m.
    fn default() -> Self {
        Material { stiffness: 486.0, damping: 5.0 }
    }
}

/// One material per spring kind, indexed by [`SpringKind`]; changeable between steps.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Materials {
    /// Structural springs.
    pub structural: Material,
    /// Shear springs.
    pub shear: Material,
    /// Bending springs.
    pub bending: Material,
}

impl Materials {
    /// The same material for every kind.
    pub fn uniform(material: Material) -> Self {
        Materials { structural: material, shear: material, bending: material }
    }

    /// The material of `kind`.
    pub fn get(&self, kind: SpringKind) -> Material {
        match kind {
            SpringKind::Structural => self.structural,
            SpringKind::Shear => self.shear,
            SpringKind::Bending => self.bending,
        }
    }

    /// Mutable access to the material of `kind`.
    pub fn get_mut(&mut self, kind: SpringKind) -> &mut Material {
        match kind {
            SpringKind::Structural => &mut self.structural,
            SpringKind::Shear => &mut self.shear,
            SpringKind::Bending => &mut self.bending,
        }
    }
}
