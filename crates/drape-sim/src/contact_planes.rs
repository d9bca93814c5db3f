//! Contact planes: what each particle may meet of the colliders during a step of many
//! substeps, found once at the step's start.
//!
//! XPBD meets the colliders in every substep, up to 64 a step, and a mesh collider's
//! closest-point query (parry's bounding-volume hierarchy) was most of the time of a cloth
//! lying on one (the `table` preset). As small-step XPBD does (Macklin et al. 2019, "Small
//! steps in physics simulation": collision detection once per frame, its contacts kept
//! through the substeps), each particle's colliders are looked at once per step, from where
//! it starts, within the thickness plus `reach`, how far it may move in the step:
//!
//! - none within it (**clear**): while the particle stays within `reach` of its start, every
//!   collider is farther than the thickness (a signed distance changes no faster than the
//!   point moves), so none can touch it — exactly what asking them would have found;
//! - one mesh within it: that mesh's surface as the **plane** through the closest point,
//!   with the surface's normal there — exact over a face; at an edge or a corner the tangent
//!   plane there, which keeps a particle outside a convex edge (the solid lies behind it)
//!   and may hold it up to its motion along the edge beyond it;
//! - anything else (a capsule, a box or a ball, whose own queries are cheap and exact, or
//!   several colliders at once): the colliders within it (**near**) asked in every substep,
//!   as without planes — the others cannot touch it, as for a clear particle.
//!
//! A particle that moves farther than `reach` from its start during the step (a whip) is
//! asked of every collider from then on, and so is every particle of a scene with more than
//! [`MAX_NEAR`] colliders near one.

use glam::Vec3;

use crate::colliders::ColliderShape;
use crate::contact::Solids;
use crate::environment::Environment;
use crate::parallel;

/// Each particle's way of meeting the colliders during one step.
#[derive(Debug, Default)]
pub(crate) struct ContactPlanes {
    entries: Vec<Entry>,
    /// How far a particle may move from its start before its entry no longer holds, squared.
    reach_squared: f32,
}

/// One particle's: where it started the step, and what it meets.
#[derive(Clone, Copy, Debug)]
struct Entry {
    at: Vec3,
    kind: Kind,
}

#[derive(Clone, Copy, Debug)]
enum Kind {
    Clear,
    Plane {
        collider: u32,
        point: Vec3,
        normal: Vec3,
    },
    /// The colliders whose bits are set (collider k: bit k).
    Near(u64),
    All,
}

/// Colliders a particle's entry can name as near: the bits of a `u64`.
pub(crate) const MAX_NEAR: usize = 64;

impl ContactPlanes {
    /// Looks at the colliders from every particle's start `x` for a step in which a particle
    /// moves at most about `reach` (m); fixed particles meet nothing.
    pub(crate) fn refresh(&mut self, env: &Environment, fixed: &[bool], x: &[Vec3], reach: f32) {
        self.reach_squared = reach * reach;
        let band = env.collision.thickness + reach;
        self.entries.resize(x.len(), Entry { at: Vec3::ZERO, kind: Kind::All });
        parallel::for_each_mut(&mut self.entries, |i, entry| {
            *entry = Entry { at: x[i], kind: if fixed[i] { Kind::Clear } else { kind_at(env, x[i], band) } };
        });
    }

    /// What particle `i`, now at `x`, meets of `env`'s colliders (the environment the
    /// planes were found in).
    #[inline]
    pub(crate) fn solids<'a>(&self, env: &'a Environment, i: usize, x: Vec3) -> Solids<'a> {
        let Some(entry) = self.entries.get(i) else { return Solids::All };
        if (x - entry.at).length_squared() > self.reach_squared {
            return Solids::All;
        }
        match entry.kind {
            Kind::Clear => Solids::Clear,
            Kind::Plane { collider, point, normal } => match env.colliders.get(collider as usize) {
                Some(collider) => Solids::Plane { collider, point, normal },
                None => Solids::All,
            },
            Kind::Near(mask) => Solids::Near(mask),
            Kind::All => Solids::All,
        }
    }
}

/// What a particle at `x` meets within `band` of its colliders' surfaces.
fn kind_at(env: &Environment, x: Vec3, band: f32) -> Kind {
    let mut near = env.colliders.iter().enumerate().filter_map(|(k, c)| c.surface(x, band).map(|s| (k, c, s)));
    match (near.next(), near.next()) {
        (None, _) => Kind::Clear,
        (Some((k, collider, surface)), None) if matches!(collider.shape, ColliderShape::Mesh(_)) => {
            Kind::Plane { collider: k as u32, point: x - surface.normal * surface.distance, normal: surface.normal }
        }
        (Some(first), second) => {
            let mut every = std::iter::once(first).chain(second).chain(near);
            let mask = every.try_fold(0u64, |mask, (k, ..)| (k < MAX_NEAR).then(|| mask | 1 << k));
            mask.map_or(Kind::All, Kind::Near)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::colliders::mesh::tests::cube;
    use crate::colliders::{Collider, ColliderShape};
    use crate::contact::{Impacts, resolve_run_with};
    use crate::environment::ContactMaterial;

    /// Impacts after a substep of 1 ms.
    const FALLING: Impacts = Impacts { resting_speed: 0.02, step: 0.001 };

    /// The unit cube as a mesh collider, nothing else.
    fn cube_world() -> Environment {
        let mut env = Environment::default();
        (env.sphere.enabled, env.ground.enabled) = (false, false);
        let material = ContactMaterial { friction: 0.5, restitution: 0.3 };
        env.colliders.push(Collider::new(ColliderShape::Mesh(cube(false)), material));
        env
    }

    /// Each point of `x` with velocity `v` after one contact response, with the planes (from
    /// the first particle on) or asking every collider.
    fn respond(env: &Environment, x: &[Vec3], v: Vec3, planes: Option<&ContactPlanes>) -> Vec<[u32; 6]> {
        let n = x.len();
        let mut xs: [Vec<f32>; 3] = std::array::from_fn(|k| x.iter().map(|p| p[k]).collect());
        let mut vs: [Vec<f32>; 3] = std::array::from_fn(|k| vec![v[k]; n]);
        let [a, b, c] = &mut xs;
        let [d, e, f] = &mut vs;
        resolve_run_with(env, &vec![false; n], [a, b, c], [d, e, f], FALLING, planes.map(|p| (p, 0)));
        (0..n).map(|i| [xs[0][i], xs[1][i], xs[2][i], vs[0][i], vs[1][i], vs[2][i]].map(f32::to_bits)).collect()
    }

    /// From starts on a lattice through and around the cube and a capsule beside it, points up
    /// to the reach away in eight directions: wherever a start is clear of both, or near the
    /// capsule (alone or with the cube), each such point is left exactly (bit for bit) as
    /// asking every collider leaves it; points farther than the reach ask them all again. Some
    /// starts are clear, some meet the cube through a plane, some are near the capsule.
    #[test]
    fn a_particle_clear_of_the_colliders_meets_nothing_within_its_reach() {
        let mut env = cube_world();
        let capsule = ColliderShape::Capsule { start: Vec3::new(1.2, 0.2, 0.5), end: Vec3::new(1.2, 0.8, 0.5), radius: 0.1 };
        env.colliders.push(Collider::new(capsule, ContactMaterial { friction: 0.2, restitution: 0.5 }));
        let reach = 0.05;
        // Spaced 7 cm from −0.31: some starts lie 1–5 cm off a face, within the reach plus the
        // thickness, where a point moved by the reach may touch.
        let starts: Vec<Vec3> =
            (0..24usize.pow(3)).map(|k| Vec3::new((k % 24) as f32, ((k / 24) % 24) as f32, (k / 576) as f32) * 0.07 - 0.31).collect();
        let mut planes = ContactPlanes::default();
        planes.refresh(&env, &vec![false; starts.len()], &starts, reach);
        let (mut clear, mut plane, mut near) = (0, 0, 0);
        for octant in 0..8 {
            let sign = |bit: usize| if octant >> bit & 1 == 1 { 1.0 } else { -1.0 };
            let away = Vec3::new(sign(0), sign(1), sign(2)).normalize() * reach * 0.999;
            let moved: Vec<Vec3> = starts.iter().map(|&s| s + away).collect();
            let (with, without) =
                (respond(&env, &moved, Vec3::new(0.1, -0.5, 0.2), Some(&planes)), respond(&env, &moved, Vec3::new(0.1, -0.5, 0.2), None));
            for (i, x) in moved.iter().enumerate() {
                match planes.solids(&env, i, *x) {
                    Solids::Clear => {
                        clear += 1;
                        assert_eq!(with[i], without[i], "start {}, at {x}", starts[i]);
                    }
                    Solids::Near(mask) => {
                        near += 1;
                        assert!(mask & 2 != 0, "near the capsule: {mask:b}");
                        assert_eq!(with[i], without[i], "start {}, at {x}", starts[i]);
                    }
                    Solids::Plane { .. } => plane += 1,
                    Solids::All => {}
                }
                assert!(matches!(planes.solids(&env, i, starts[i] + away * 1.01 / 0.999), Solids::All), "beyond the reach");
            }
        }
        assert!(clear > 1000 && plane > 1000 && near > 100, "{clear} clear, {plane} through a plane, {near} near the capsule");
    }

    /// Over a face the plane is the face: particles that started 2 mm above the cube's top,
    /// pressed up to 1 mm into it and sliding, are pushed out and slowed as asking the mesh
    /// does, within rounding; beyond the top's edge the plane still leaves them outside the cube.
    #[test]
    fn over_a_face_the_plane_is_the_face_and_beyond_an_edge_it_keeps_the_particle_out() {
        let env = cube_world();
        let thickness = env.collision.thickness;
        let starts: Vec<Vec3> = (0..81).map(|k| Vec3::new(0.1 + (k % 9) as f32 * 0.1, 1.002, 0.1 + (k / 9) as f32 * 0.1)).collect();
        let mut planes = ContactPlanes::default();
        planes.refresh(&env, &vec![false; starts.len()], &starts, 0.01);
        let pressed: Vec<Vec3> = starts.iter().map(|&s| s - Vec3::new(0.0, 0.003, 0.0)).collect();
        let v = Vec3::new(0.3, -0.4, 0.1);
        let (with, without) = (respond(&env, &pressed, v, Some(&planes)), respond(&env, &pressed, v, None));
        let vector = |bits: [u32; 6]| bits.map(f32::from_bits);
        for i in 0..pressed.len() {
            assert!(matches!(planes.solids(&env, i, pressed[i]), Solids::Plane { .. }));
            let (a, b) = (vector(with[i]), vector(without[i]));
            assert!(a.iter().zip(&b).all(|(a, b)| (a - b).abs() <= 1e-6), "{a:?} against {b:?}");
            assert!((a[1] - (1.0 + thickness)).abs() <= 1e-6, "pushed to the thickness above the top: {a:?}");
        }
        // A particle that started over the top 1 mm from its edge and moved 5 mm past it, 2 mm
        // below the top's level: outside the cube still, and kept there.
        let start = [Vec3::new(0.999, 1.002, 0.5)];
        planes.refresh(&env, &[false], &start, 0.01);
        let out = vector(respond(&env, &[Vec3::new(1.005, 0.998, 0.5)], v, Some(&planes))[0]);
        let distance = env.colliders[0].surface(Vec3::new(out[0], out[1], out[2]), 1.0).map(|s| s.distance);
        assert!(distance.is_some_and(|d| d >= 0.0), "outside the cube: {distance:?}");
    }
}
