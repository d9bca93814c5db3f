//! Collision response against the ground plane and the sphere: the collide step of every
//! integrator's loop (compute forces, integrate, collide, apply constraints).
//!
//! A penetrating particle is moved to the nearest surface point. If it was approaching the
//! surface, its normal velocity leaves at -e times the approach speed (restitution), and its
//! tangential velocity is reduced by Coulomb friction: the tangential impulse is at most mu
//! times the normal impulse that stops the approach, and sticking when that suffices.
//! Approach speeds below `resting_speed` (what gravity adds over about two steps) are treated
//! as resting contact, with no bounce, so that a sliding particle decelerates at exactly mu g.

use glam::Vec3;

use crate::environment::{ContactMaterial, Environment};
use crate::parallel;

/// Resolves contacts of every free particle with every enabled collider.
///
/// `resting_speed`: approach speeds below it are not bounced (pass 2 |g| h for a step h).
pub fn resolve(env: &Environment, fixed: &[bool], x: &mut [Vec3], v: &mut [Vec3], resting_speed: f32) {
    if !env.ground.enabled && !env.sphere.enabled {
        return;
    }
    parallel::for_each_mut2(x, v, |i, x, v| {
        if !fixed[i] {
            resolve_particle(env, x, v, resting_speed);
        }
    });
}

/// [`resolve`] for a run of particles stored as struct-of-arrays (`fixed`, `x` and `v` of one
/// length): only particles that may touch a collider are looked at.
#[inline(always)]
pub fn resolve_run(env: &Environment, fixed: &[bool], x: [&mut [f32]; 3], v: [&mut [f32]; 3], resting_speed: f32) {
    let (ground, sphere) = (env.ground.enabled, env.sphere.enabled);
    if !ground && !sphere {
        return;
    }
    let ([xs, ys, zs], [vx, vy, vz]) = (x, v);
    // Most runs of a cloth touch nothing: the lowest particle says so (a loop that vectorises).
    if !sphere && ys.iter().fold(f32::INFINITY, |low, &y| low.min(y)) >= env.ground.height {
        return;
    }
    for i in 0..fixed.len() {
        if fixed[i] || !(sphere || ys[i] < env.ground.height) {
            continue;
        }
        let (mut x, mut v) = (Vec3::new(xs[i], ys[i], zs[i]), Vec3::new(vx[i], vy[i], vz[i]));
        resolve_particle(env, &mut x, &mut v, resting_speed);
        (xs[i], ys[i], zs[i], vx[i], vy[i], vz[i]) = (x.x, x.y, x.z, v.x, v.y, v.z);
    }
}

/// Contact response for one particle: sphere, then ground; a particle the ground pushed back
/// into the sphere (in the crevice where a low sphere meets the ground) leaves it horizontally,
/// which keeps it above the ground.
#[inline]
pub fn resolve_particle(env: &Environment, x: &mut Vec3, v: &mut Vec3, resting_speed: f32) {
    resolve_particle_scaled(env, x, v, resting_speed, 1.0);
}

/// [`resolve_particle`] with Coulomb's bound on the friction impulse scaled by
/// `friction_scale`: for a step that advances time h while its velocities change over an
/// effective step h_e (BDF2: h_e = 2h/3), the normal impulse the contact absorbs is m v_n
/// gathered over h_e, so the friction it allows over h is μ v_n h / h_e (scale h / h_e).
#[inline]
pub fn resolve_particle_scaled(env: &Environment, x: &mut Vec3, v: &mut Vec3, resting_speed: f32, friction_scale: f32) {
    let sphere = &env.sphere;
    let ground = &env.ground;
    if sphere.enabled {
        let offset = *x - sphere.center;
        let distance = offset.length();
        if distance < sphere.radius {
            let normal = if distance > 0.0 { offset / distance } else { Vec3::Y };
            *x = sphere.center + normal * sphere.radius;
            respond(x, v, normal, 0.0, scaled(sphere.contact, friction_scale), resting_speed);
        }
    }
    if ground.enabled && x.y < ground.height {
        respond(x, v, Vec3::Y, ground.height - x.y, scaled(ground.contact, friction_scale), resting_speed);
        if sphere.enabled {
            leave_sphere_horizontally(env, x, v, resting_speed);
        }
    }
}

/// `material` with its friction coefficient scaled.
fn scaled(material: ContactMaterial, friction_scale: f32) -> ContactMaterial {
    ContactMaterial { friction: material.friction * friction_scale, ..material }
}

/// Moves a particle inside the sphere out along the horizontal radius at its height.
fn leave_sphere_horizontally(env: &Environment, x: &mut Vec3, v: &mut Vec3, resting_speed: f32) {
    let sphere = &env.sphere;
    let offset = *x - sphere.center;
    if offset.length() >= sphere.radius {
        return;
    }
    let ring = (sphere.radius * sphere.radius - offset.y * offset.y).max(0.0).sqrt();
    let across = Vec3::new(offset.x, 0.0, offset.z);
    let normal = across.try_normalize().unwrap_or(Vec3::X);
    let target = sphere.center + Vec3::new(0.0, offset.y, 0.0) + normal * ring;
    *x = target;
    respond(x, v, normal, 0.0, sphere.contact, resting_speed);
}

/// Pushes `x` out by `depth` along `normal` and applies restitution and friction to `v`.
#[inline]
fn respond(x: &mut Vec3, v: &mut Vec3, normal: Vec3, depth: f32, material: ContactMaterial, resting_speed: f32) {
    *x += normal * depth;
    let vn = v.dot(normal);
    if vn >= 0.0 {
        return;
    }
    let tangential = *v - normal * vn;
    let speed_t = tangential.length();
    let approach = -vn;
    let keep = if speed_t > 0.0 { (1.0 - material.friction * approach / speed_t).max(0.0) } else { 0.0 };
    let bounce = if approach > resting_speed { material.restitution * approach } else { 0.0 };
    *v = tangential * keep + normal * bounce;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn penetrating_particle_is_lifted_and_bounced_with_restitution() {
        let mut env = Environment::default();
        env.sphere.enabled = false;
        env.ground.contact = ContactMaterial { friction: 0.0, restitution: 0.5 };
        let mut x = Vec3::new(0.0, -0.01, 0.0);
        let mut v = Vec3::new(1.0, -2.0, 0.0);
        resolve_particle(&env, &mut x, &mut v, 0.1);
        assert_eq!(x.y, 0.0);
        assert!((v - Vec3::new(1.0, 1.0, 0.0)).length() < 1e-6);
    }

    #[test]
    fn particle_in_the_crevice_of_a_sunken_sphere_ends_outside_both() {
        let mut env = Environment::default();
        env.sphere.center = Vec3::new(0.0, 0.1, 0.0);
        // Just inside the sphere near its bottom, so the radial push-out goes below the ground.
        let mut x = Vec3::new(0.05, 0.0 - 0.15, 0.0);
        let mut v = Vec3::ZERO;
        resolve_particle(&env, &mut x, &mut v, 0.1);
        assert!(x.y >= -1e-6, "above ground: {x}");
        assert!(x.distance(env.sphere.center) >= env.sphere.radius - 1e-5, "outside the sphere: {x}");
    }

    #[test]
    fn particle_inside_sphere_ends_on_its_surface() {
        let env = Environment::default();
        let mut x = env.sphere.center + Vec3::new(0.0, 0.1, 0.0);
        let mut v = Vec3::new(0.0, -1.0, 0.0);
        resolve_particle(&env, &mut x, &mut v, 0.1);
        assert!((x.distance(env.sphere.center) - env.sphere.radius).abs() < 1e-6);
        assert!(v.y >= 0.0);
    }
}
