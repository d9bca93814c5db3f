//! Collision response against the ground plane, the sphere and the colliders: the collide
//! step of every integrator's loop (compute forces, integrate, collide, apply constraints).
//!
//! The cloth has a thickness h ([`crate::Collision::thickness`]): a particle closer than h to
//! a surface (or inside it) is moved along the surface normal to distance h. If it was
//! approaching the surface (relative to the surface's own velocity), its normal velocity
//! leaves at -e times the approach speed (restitution), and its tangential velocity is reduced
//! by Coulomb friction: the tangential impulse is at most mu times the normal impulse that
//! stops the approach, and sticking when that suffices. Only an impact bounces: a particle
//! that started the substep in contact (pressed into the surface by the substep's forces, not
//! arriving from outside it) and approach speeds below [`Impacts::resting_speed`] (what
//! gravity adds over about two substeps) are resting contact, with no bounce, so that a
//! sliding particle decelerates at exactly mu g and a cloth pressed onto the ground by its own
//! layers lies still instead of bouncing at e times its press speed every step.

use glam::Vec3;

use crate::colliders::Collider;
use crate::contact_planes::{ContactPlanes, MAX_NEAR};
use crate::environment::{ContactMaterial, Environment};
use crate::parallel;

/// Most passes over the sphere and the colliders for one particle.
const SOLID_PASSES: usize = 4;

/// A particle that started its substep within this distance (m) of where contacts keep it
/// was in contact, not arriving: f32 rounding of positions near 1 m, with margin.
const ARRIVAL_SLACK: f32 = 1.0e-5;

/// What tells an impact, which bounces with the restitution, from resting contact, which does
/// not, for the substep just taken.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Impacts {
    /// Approach speeds below this never bounce, m/s (2 |g| h for a substep h).
    pub resting_speed: f32,
    /// The time over which a particle moved at its present velocity, s: its substep's start
    /// was x − step · v (the substep h; BDF2's effective step h_e; for forward Euler, whose
    /// position moved at the velocity before the substep, an estimate). A particle whose
    /// start lay within the surface's thickness was pressed in, not arriving.
    pub step: f32,
}

/// Resolves contacts of every free particle with every enabled collider.
///
/// `impacts` tells the impacts that bounce from resting contact.
pub fn resolve(env: &Environment, fixed: &[bool], x: &mut [Vec3], v: &mut [Vec3], impacts: Impacts) {
    if !env.ground.enabled && !env.has_solids() {
        return;
    }
    parallel::for_each_mut2(x, v, |i, x, v| {
        if !fixed[i] && may_touch(env, *x) {
            resolve_particle(env, x, v, impacts);
        }
    });
}

/// Whether a particle at `x` may touch something (a cheap test before [`resolve_particle`]):
/// false only where that would certainly leave it as it is — above the ground's level, clear
/// of the sphere by more than the rounding of its distance (compared squared, with a margin of
/// 10⁻⁵ of the reach, so no square root is taken for it) and outside every other collider's
/// bounding box grown by the thickness (where [`crate::colliders::Collider::surface`] finds
/// nothing).
#[inline(always)]
pub fn may_touch(env: &Environment, x: Vec3) -> bool {
    may_touch_with(env, x, Solids::All)
}

/// [`may_touch`] with the colliders `solids` says to look at.
#[inline(always)]
fn may_touch_with(env: &Environment, x: Vec3, solids: Solids) -> bool {
    let (sphere, thickness) = (&env.sphere, env.collision.thickness);
    let near_sphere = || {
        let reach = (sphere.radius + thickness) * (1.0 + 1e-5);
        (x - sphere.center).length_squared() <= reach * reach
    };
    let near_colliders = || match solids {
        Solids::All => asked(env, None).any(|c| c.may_reach(x, thickness)),
        Solids::Near(mask) => asked(env, Some(mask)).any(|c| c.may_reach(x, thickness)),
        Solids::Plane { .. } => true,
        Solids::Clear => false,
    };
    x.y <= env.ground_level() || (sphere.enabled && near_sphere()) || near_colliders()
}

/// The colliders to ask, in order: all of them, or those among the first [`MAX_NEAR`] whose
/// bits are set in `mask` (collider k: bit k).
#[inline]
fn asked(env: &Environment, mask: Option<u64>) -> impl Iterator<Item = &Collider> {
    let wanted = move |k: usize| mask.is_none_or(|mask| k < MAX_NEAR && mask >> k & 1 == 1);
    env.colliders.iter().enumerate().filter(move |(k, _)| wanted(*k)).map(|(_, c)| c)
}

/// Which of the colliders ([`Environment::colliders`]) a contact response looks at.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Solids<'a> {
    /// Every collider, each asked for its surface.
    All,
    /// The colliders whose bits are set (collider k: bit k), each asked; the others are
    /// known to be out of reach ([`ContactPlanes`]).
    Near(u64),
    /// None: the particle is known to be clear of them all ([`ContactPlanes`]).
    Clear,
    /// One collider's surface as the plane through `point` with outward unit `normal`.
    Plane { collider: &'a Collider, point: Vec3, normal: Vec3 },
}

/// Whether a particle at `x` touches a collider or the ground: within `margin` of where
/// [`resolve_particle`] keeps it (the surface plus the thickness), so a contact force may hold it.
pub fn touching(env: &Environment, x: Vec3, margin: f32) -> bool {
    let mut touching = false;
    planes_near(env, x, margin, true, |_| touching = true);
    touching
}

/// A surface a particle rests on, as the plane where contacts keep it: n · x ≥ `level`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RestingPlane {
    /// Outward unit normal.
    pub normal: Vec3,
    /// n · x where contacts keep a particle (the surface plus the thickness).
    pub level: f32,
    /// The surface's velocity.
    pub velocity: Vec3,
    /// The surface's friction and restitution.
    pub material: ContactMaterial,
}

/// Calls `found` with the plane of each surface (the ground where `ground`, the sphere, each
/// collider) whose contact level a particle at `x` lies within `margin` of, or below: the
/// tangent plane at the closest point, raised by the thickness.
pub(crate) fn planes_near(env: &Environment, x: Vec3, margin: f32, ground: bool, mut found: impl FnMut(RestingPlane)) {
    let thickness = env.collision.thickness;
    if ground && env.ground.enabled && x.y <= env.ground_level() + margin {
        found(RestingPlane { normal: Vec3::Y, level: env.ground_level(), velocity: Vec3::ZERO, material: env.ground.contact });
    }
    let sphere = &env.sphere;
    if sphere.enabled {
        let offset = x - sphere.center;
        let reach = sphere.radius + thickness;
        if offset.length() <= reach + margin {
            let normal = offset.normalize_or(Vec3::Y);
            let level = normal.dot(sphere.center) + reach;
            found(RestingPlane { normal, level, velocity: Vec3::ZERO, material: sphere.contact });
        }
    }
    for collider in &env.colliders {
        if let Some(surface) = collider.surface(x, thickness + margin).filter(|s| s.distance <= thickness + margin) {
            let level = surface.normal.dot(x) - surface.distance + thickness;
            found(RestingPlane { normal: surface.normal, level, velocity: collider.velocity, material: collider.contact });
        }
    }
}

/// [`resolve`] for a run of particles stored as struct-of-arrays (`fixed`, `x` and `v` of one
/// length): only particles that may touch a collider are looked at.
#[inline(always)]
pub fn resolve_run(env: &Environment, fixed: &[bool], x: [&mut [f32]; 3], v: [&mut [f32]; 3], impacts: Impacts) {
    resolve_run_with(env, fixed, x, v, impacts, None);
}

/// [`resolve_run`] for the run of particles from `start`, meeting the colliders through this
/// step's `planes` where given ([`ContactPlanes`]).
#[inline(always)]
pub(crate) fn resolve_run_with(
    env: &Environment,
    fixed: &[bool],
    x: [&mut [f32]; 3],
    v: [&mut [f32]; 3],
    impacts: Impacts,
    planes: Option<(&ContactPlanes, usize)>,
) {
    let solids = env.has_solids();
    if !env.ground.enabled && !solids {
        return;
    }
    let level = env.ground_level();
    let ([xs, ys, zs], [vx, vy, vz]) = (x, v);
    // Most runs of a cloth touch nothing: the lowest particle says so (a loop that vectorises).
    if !solids && ys.iter().fold(f32::INFINITY, |low, &y| low.min(y)) >= level {
        return;
    }
    for i in 0..fixed.len() {
        let at = Vec3::new(xs[i], ys[i], zs[i]);
        let solids = planes.map_or(Solids::All, |(planes, start)| planes.solids(env, start + i, at));
        if fixed[i] || !may_touch_with(env, at, solids) {
            continue;
        }
        let (mut x, mut v) = (at, Vec3::new(vx[i], vy[i], vz[i]));
        resolve_particle_with(env, &mut x, &mut v, impacts, 1.0, solids);
        (xs[i], ys[i], zs[i], vx[i], vy[i], vz[i]) = (x.x, x.y, x.z, v.x, v.y, v.z);
    }
}

/// Contact response for one particle: sphere, colliders, then ground; a particle the ground
/// pushed back into the sphere (in the crevice where a low sphere meets the ground) leaves it
/// horizontally, which keeps it above the ground.
#[inline]
pub fn resolve_particle(env: &Environment, x: &mut Vec3, v: &mut Vec3, impacts: Impacts) {
    resolve_particle_scaled(env, x, v, impacts, 1.0);
}

/// [`resolve_particle`] with Coulomb's bound on the friction impulse scaled by
/// `friction_scale`: for a step that advances time h while its velocities change over an
/// effective step h_e (BDF2: h_e = 2h/3), the normal impulse the contact absorbs is m v_n
/// gathered over h_e, so the friction it allows over h is μ v_n h / h_e (scale h / h_e).
#[inline]
pub fn resolve_particle_scaled(env: &Environment, x: &mut Vec3, v: &mut Vec3, impacts: Impacts, friction_scale: f32) {
    resolve_particle_with(env, x, v, impacts, friction_scale, Solids::All);
}

/// [`resolve_particle_scaled`] against the colliders `solids` says.
#[inline]
fn resolve_particle_with(env: &Environment, x: &mut Vec3, v: &mut Vec3, impacts: Impacts, friction_scale: f32, solids: Solids) {
    let sphere = &env.sphere;
    let thickness = env.collision.thickness;
    // Where solids overlap (or meet the ground), pushing out of one may push into another:
    // passes until none pushes (alternating projections, which settle in a crevice). A pass
    // that pushes nothing has found the particle outside everything.
    let mut settled = false;
    for _ in 0..SOLID_PASSES {
        let mut pushed = false;
        if sphere.enabled {
            let offset = *x - sphere.center;
            let distance = offset.length();
            let reach = sphere.radius + thickness;
            if distance < reach {
                let normal = if distance > 0.0 { offset / distance } else { Vec3::Y };
                respond(x, v, normal, reach - distance, Vec3::ZERO, scaled(sphere.contact, friction_scale), impacts);
                *x = sphere.center + normal * reach;
                pushed = true;
            }
        }
        // Within the thickness of a collider's surface at `distance` along `normal`: pushed out.
        let meet = |x: &mut Vec3, v: &mut Vec3, collider: &Collider, distance: f32, normal: Vec3| {
            let within = distance < thickness;
            if within {
                respond(x, v, normal, thickness - distance, collider.velocity, scaled(collider.contact, friction_scale), impacts);
            }
            within
        };
        match solids {
            Solids::All | Solids::Near(_) => {
                let mask = if let Solids::Near(mask) = solids { Some(mask) } else { None };
                for collider in asked(env, mask) {
                    if let Some(surface) = collider.surface_from(*x, came_from(*x, *v, collider, impacts), thickness) {
                        pushed |= meet(x, v, collider, surface.distance, surface.normal);
                    }
                }
            }
            Solids::Plane { collider, point, normal } => pushed |= meet(x, v, collider, normal.dot(*x - point), normal),
            Solids::Clear => {}
        }
        let level = env.ground_level();
        if x.y < level {
            respond(x, v, Vec3::Y, level - x.y, Vec3::ZERO, scaled(env.ground.contact, friction_scale), impacts);
            pushed = true;
        }
        if !pushed || !env.has_solids() {
            settled = true;
            break;
        }
    }
    if !settled {
        leave_overlapping_solids(env, x, v, impacts);
    }
    if sphere.enabled && x.y <= env.ground_level() {
        leave_sphere_horizontally(env, x, v, impacts);
    }
}

/// A particle still inside some solid (or under the ground) after the passes is in a crevice
/// where solids overlap: it leaves along d, the sum of the normals of every solid it is inside
/// or touching (out of the wedge they make), far enough to clear each: t = max depth_i /
/// (n_i · d), until it is outside all (a few steps at most).
fn leave_overlapping_solids(env: &Environment, x: &mut Vec3, v: &mut Vec3, impacts: Impacts) {
    let thickness = env.collision.thickness;
    let mut active: [(Vec3, f32); MAX_ACTIVE] = [(Vec3::ZERO, 0.0); MAX_ACTIVE];
    for _ in 0..SOLID_PASSES {
        let mut count = 0;
        let mut add = |normal: Vec3, depth: f32| {
            if depth > -1e-5 && count < MAX_ACTIVE {
                active[count] = (normal, depth);
                count += 1;
            }
        };
        let sphere = &env.sphere;
        if sphere.enabled {
            let offset = *x - sphere.center;
            add(offset.normalize_or(Vec3::Y), sphere.radius + thickness - offset.length());
        }
        for collider in &env.colliders {
            if let Some(surface) = collider.surface_from(*x, came_from(*x, *v, collider, impacts), thickness) {
                add(surface.normal, thickness - surface.distance);
            }
        }
        if env.ground.enabled {
            add(Vec3::Y, env.ground_level() - x.y);
        }
        let active = &active[..count];
        if active.iter().all(|&(_, depth)| depth <= 1e-6) {
            return;
        }
        let Some(direction) = active.iter().map(|&(n, _)| n).sum::<Vec3>().try_normalize() else { return };
        let reach =
            active.iter().filter(|&&(_, depth)| depth > 0.0).map(|&(n, depth)| depth / n.dot(direction).max(0.1)).fold(0.0, f32::max);
        let material = ContactMaterial { friction: 0.0, restitution: 0.0 };
        respond(x, v, direction, reach, Vec3::ZERO, material, impacts);
    }
}

/// Where a particle at `x` moving at `v` was, relative to `collider`, when its substep began:
/// x − step (v − v_collider) ([`Impacts::step`]); an open mesh tells by it which side the
/// particle came from ([`Collider::surface_from`]).
#[inline]
fn came_from(x: Vec3, v: Vec3, collider: &Collider, impacts: Impacts) -> Vec3 {
    x - (v - collider.velocity) * impacts.step
}

/// Most solids a particle is inside or touching at once that [`leave_overlapping_solids`]
/// weighs.
const MAX_ACTIVE: usize = 8;

/// `material` with its friction coefficient scaled.
fn scaled(material: ContactMaterial, friction_scale: f32) -> ContactMaterial {
    ContactMaterial { friction: material.friction * friction_scale, ..material }
}

/// Moves a particle inside the sphere (grown by the thickness) out along the horizontal radius
/// at its height.
fn leave_sphere_horizontally(env: &Environment, x: &mut Vec3, v: &mut Vec3, impacts: Impacts) {
    let sphere = &env.sphere;
    let reach = sphere.radius + env.collision.thickness;
    let offset = *x - sphere.center;
    if offset.length() >= reach {
        return;
    }
    let ring = (reach * reach - offset.y * offset.y).max(0.0).sqrt();
    let across = Vec3::new(offset.x, 0.0, offset.z);
    let normal = across.try_normalize().unwrap_or(Vec3::X);
    let target = sphere.center + Vec3::new(0.0, offset.y, 0.0) + normal * ring;
    respond(x, v, normal, ring - across.length(), Vec3::ZERO, sphere.contact, impacts);
    *x = target;
}

/// Pushes `x` out by `depth` along `normal` and applies restitution and friction to `v`
/// relative to `surface_velocity`, the velocity of the surface touched. It bounces only an
/// impact: approaching faster than the resting speed, from a start outside the thickness
/// (depth < step × approach: part of its substep's motion lay outside).
#[inline]
fn respond(x: &mut Vec3, v: &mut Vec3, normal: Vec3, depth: f32, surface_velocity: Vec3, material: ContactMaterial, impacts: Impacts) {
    *x += normal * depth;
    let relative = *v - surface_velocity;
    let vn = relative.dot(normal);
    if vn >= 0.0 {
        return;
    }
    let tangential = relative - normal * vn;
    let speed_t = tangential.length();
    let approach = -vn;
    let keep = if speed_t > 0.0 { (1.0 - material.friction * approach / speed_t).max(0.0) } else { 0.0 };
    let arrived = depth < impacts.step * approach - ARRIVAL_SLACK;
    let bounce = if approach > impacts.resting_speed && arrived { material.restitution * approach } else { 0.0 };
    *v = surface_velocity + tangential * keep + normal * bounce;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Impacts after a substep of 10 ms (0.1 m/s is twice what gravity adds over it).
    const FALLING: Impacts = Impacts { resting_speed: 0.1, step: 0.01 };

    #[test]
    fn a_particle_that_may_touch_nothing_is_left_as_it_is() {
        // Points within 4 × 10⁻⁵ of the sphere's reach, relatively, on every side (the test's
        // margin is 10⁻⁵): wherever the cheap test says no, the full response must change no bit.
        let sphere = crate::environment::Sphere { enabled: true, center: Vec3::new(0.1, 0.35, -0.2), radius: 0.3, ..Default::default() };
        let mut env = Environment { sphere, ..Environment::default() };
        let reach = env.sphere.radius + env.collision.thickness;
        let (mut skipped, mut near) = (0, 0);
        for k in 0..4000 {
            let (a, b) = (k as f32 * 0.618_034, k as f32 * 0.414_214);
            let direction = Vec3::new(a.cos() * b.sin(), b.cos(), a.sin() * b.sin());
            let nudge = 1.0 + ((k % 81) as f32 - 40.0) * 1e-6;
            let x = env.sphere.center + direction * reach * nudge;
            let v = Vec3::new(0.3, -1.0, 0.2);
            let (mut after_x, mut after_v) = (x, v);
            resolve_particle(&env, &mut after_x, &mut after_v, FALLING);
            if !may_touch(&env, x) {
                skipped += 1;
                assert_eq!(
                    (after_x.to_array().map(f32::to_bits), after_v.to_array().map(f32::to_bits)),
                    (x.to_array().map(f32::to_bits), v.to_array().map(f32::to_bits)),
                    "{x}"
                );
            }
            near += usize::from(after_x != x);
        }
        // Far away it says no; some points of the band are inside and are pushed.
        assert!(!may_touch(&env, env.sphere.center + Vec3::new(0.0, 0.0, 2.0 * reach)));
        assert!(near > 0 && skipped > 0, "{near} pushed, {skipped} skipped");
        // A turned box: points on a lattice through its grown bounding box and beyond.
        let shape = crate::colliders::ColliderShape::Box {
            center: Vec3::new(1.5, 0.4, 0.0),
            half_extents: Vec3::new(0.3, 0.2, 0.1),
            rotation: 0.6,
        };
        env.colliders.push(crate::colliders::Collider::new(shape, ContactMaterial { friction: 0.5, restitution: 0.0 }));
        let (mut skipped, mut pushed) = (0, 0);
        for k in 0..27_000 {
            let (i, j, l) = (k % 30, (k / 30) % 30, k / 900);
            let x = Vec3::new(1.0 + i as f32 * 0.035, 0.1 + j as f32 * 0.021, -0.5 + l as f32 * 0.035);
            let v = Vec3::new(0.0, -0.5, 0.1);
            let (mut after_x, mut after_v) = (x, v);
            resolve_particle(&env, &mut after_x, &mut after_v, FALLING);
            pushed += usize::from(after_x != x);
            if !may_touch(&env, x) {
                skipped += 1;
                assert_eq!((after_x, after_v), (x, v), "{x}");
            }
        }
        assert!(pushed > 0 && skipped > 0, "{pushed} pushed, {skipped} skipped");
    }

    #[test]
    fn penetrating_particle_is_lifted_and_bounced_with_restitution() {
        let mut env = Environment::default();
        env.sphere.enabled = false;
        env.ground.contact = ContactMaterial { friction: 0.0, restitution: 0.5 };
        let mut x = Vec3::new(0.0, -0.01, 0.0);
        let mut v = Vec3::new(1.0, -2.0, 0.0);
        resolve_particle(&env, &mut x, &mut v, FALLING);
        assert!((x.y - env.collision.thickness).abs() < 1e-6, "lifted to the thickness above the ground: {x}");
        assert!((v - Vec3::new(1.0, 1.0, 0.0)).length() < 1e-6);
    }

    /// A particle that started the substep where the ground keeps it and was pressed in by
    /// the substep's forces (its whole motion, step × v, lies inside) rests; the same motion
    /// from 1 mm above is an impact and bounces.
    #[test]
    fn a_particle_pressed_into_the_ground_rests_and_one_arriving_bounces() {
        let mut env = Environment::default();
        env.sphere.enabled = false;
        env.ground.contact = ContactMaterial { friction: 0.0, restitution: 0.5 };
        let level = env.ground_level();
        let v = Vec3::new(0.0, -0.5, 0.0);
        for (start_above, bounce) in [(0.0, 0.0), (0.001, 0.25)] {
            let mut x = Vec3::new(0.0, level + start_above, 0.0) + v * FALLING.step;
            let mut after = v;
            resolve_particle(&env, &mut x, &mut after, FALLING);
            assert!((x.y - level).abs() < 1e-6, "{x}");
            assert!((after.y - bounce).abs() < 1e-6, "started {start_above} m above: leaves at {after}, expected {bounce} m/s");
        }
    }

    #[test]
    fn particle_in_the_crevice_of_a_sunken_sphere_ends_outside_both() {
        let mut env = Environment::default();
        env.sphere.center = Vec3::new(0.0, 0.1, 0.0);
        // Just inside the sphere near its bottom, so the radial push-out goes below the ground.
        let mut x = Vec3::new(0.05, 0.0 - 0.15, 0.0);
        let mut v = Vec3::ZERO;
        resolve_particle(&env, &mut x, &mut v, FALLING);
        let h = env.collision.thickness;
        assert!(x.y >= h - 1e-6, "above ground: {x}");
        assert!(x.distance(env.sphere.center) >= env.sphere.radius + h - 1e-5, "outside the sphere: {x}");
    }

    #[test]
    fn friction_acts_relative_to_a_moving_collider() {
        use crate::colliders::{Collider, ColliderShape};
        let mut env = Environment::default();
        env.sphere.enabled = false;
        env.ground.enabled = false;
        let shape = ColliderShape::Box { center: Vec3::new(0.0, -0.5, 0.0), half_extents: Vec3::splat(0.5), rotation: 0.0 };
        let mut belt = Collider::new(shape, ContactMaterial { friction: 10.0, restitution: 0.0 });
        belt.velocity = Vec3::new(1.0, 0.0, 0.0);
        env.colliders.push(belt);
        let mut x = Vec3::new(0.1, 0.001, 0.0);
        let mut v = Vec3::new(0.0, -0.5, 0.0);
        resolve_particle(&env, &mut x, &mut v, FALLING);
        assert!((x.y - env.collision.thickness).abs() < 1e-6, "{x}");
        assert!((v - Vec3::X).length() < 1e-6, "sticks to the moving top: {v}");
    }

    #[test]
    fn particle_inside_sphere_ends_on_its_surface() {
        let env = Environment::default();
        let mut x = env.sphere.center + Vec3::new(0.0, 0.1, 0.0);
        let mut v = Vec3::new(0.0, -1.0, 0.0);
        resolve_particle(&env, &mut x, &mut v, FALLING);
        assert!((x.distance(env.sphere.center) - env.sphere.radius - env.collision.thickness).abs() < 1e-6);
        assert!(v.y >= 0.0);
    }
}
