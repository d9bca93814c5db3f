//! Keyboard and mouse: the brief's keys for the control target, camera orbit/pan/zoom, grab.

use drape_sim::Ray;
use drape_sim::glam::{Vec2, Vec3};
use egui::{Key, PointerButton, Response};

use super::session::{MOVE_SPEED, Session, TURN_SPEED};

/// Applies held movement keys and the one-shot keys (Space pause, R reset, G grab mode),
/// unless a text field has focus.
/// Motion is `speed × frame time`, so holding a key moves at the same rate at any frame rate.
pub fn keyboard(ctx: &egui::Context, session: &mut Session) {
    if ctx.egui_wants_keyboard_input() {
        return;
    }
    let (dt, space, reset, grab, keys) = ctx.input(|i| {
        let held = |k| i.key_down(k);
        let axis = |plus, minus| held(plus) as i32 as f32 - held(minus) as i32 as f32;
        let keys = (axis(Key::D, Key::A), axis(Key::W, Key::S), axis(Key::E, Key::Q), axis(Key::Z, Key::C));
        (i.stable_dt.min(0.1), i.key_pressed(Key::Space), i.key_pressed(Key::R), i.key_pressed(Key::G), keys)
    });
    if grab {
        session.grab_mode = !session.grab_mode;
        if !session.grab_mode {
            session.sim.release();
        }
    }
    if space {
        session.paused = !session.paused;
    }
    if reset {
        session.reset();
    }
    let (x, y, z, turn) = keys;
    if x != 0.0 || y != 0.0 || z != 0.0 || turn != 0.0 {
        let delta = Vec3::new(x, y, z) * MOVE_SPEED * dt;
        session.move_target(delta, turn * TURN_SPEED.to_radians() * dt);
    }
}

/// State of a drag in progress.
#[derive(Clone, Copy, Debug, Default)]
pub struct Drag {
    /// A point on the plane the grabbed thing moves in (facing the camera): for a collider,
    /// where the pointer was on it last frame.
    plane_point: Option<Vec3>,
    /// What is dragged.
    held: Held,
}

/// What a grab-mode drag holds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Held {
    /// A particle of the cloth (through the simulation's grab spring).
    #[default]
    Cloth,
    /// A collider: one of the list (`Some(i)`) or the sphere (`None`), moved with the pointer.
    Collider(Option<usize>),
}

/// What a press in grab mode at `ray` takes hold of: the collider the ray meets first, if it
/// meets it before the cloth (which becomes the control target of the keys' Collider mode
/// too), else the cloth's particle under it (grabbed). Returns the point held.
pub fn take_hold(session: &mut Session, ray: Ray) -> Option<(Held, Vec3)> {
    let cloth = session.sim.pick(ray).map(|hit| hit.t);
    match session.collider_under(ray) {
        Some((which, t)) if cloth.is_none_or(|c| t < c) => {
            session.collider = which;
            Some((Held::Collider(which), ray.origin + ray.direction * t))
        }
        _ => session.sim.grab(ray).map(|hit| (Held::Cloth, hit.point)),
    }
}

/// Moves what `held` holds to `point` (the pointer on its plane), from `last`.
pub fn drag_to(session: &mut Session, held: Held, last: Vec3, point: Vec3) {
    match held {
        Held::Cloth => session.sim.move_grab(point),
        Held::Collider(which) => session.move_collider(which, point - last),
    }
}

/// Mouse in the viewport: left drag orbits (or, in grab mode, drags the cloth or the collider
/// under the pointer), right or middle drag pans, wheel zooms; in grab mode a right click
/// leaves grab mode.
pub fn mouse(response: &Response, session: &mut Session, drag: &mut Drag) {
    let size = Vec2::new(response.rect.width(), response.rect.height());
    let local = |p: egui::Pos2| Vec2::new(p.x - response.rect.left(), p.y - response.rect.top());
    let ctx = &response.ctx;
    if session.grab_mode {
        if response.clicked_by(PointerButton::Secondary) {
            session.grab_mode = false;
            session.sim.release();
            drag.plane_point = None;
        }
        let pressed = ctx.input(|i| i.pointer.primary_pressed());
        if pressed
            && response.hovered()
            && let Some(pos) = ctx.input(|i| i.pointer.interact_pos())
        {
            let (origin, direction) = session.view.camera.ray(local(pos), size);
            let hold = take_hold(session, Ray { origin, direction });
            drag.plane_point = hold.map(|(_, point)| point);
            drag.held = hold.map_or(Held::Cloth, |(held, _)| held);
        }
        if let (Some(point), true) = (drag.plane_point, ctx.input(|i| i.pointer.primary_down()))
            && let Some(pos) = ctx.input(|i| i.pointer.latest_pos())
        {
            let (origin, direction) = session.view.camera.ray(local(pos), size);
            let normal = session.view.camera.forward();
            let denominator = direction.dot(normal);
            if denominator.abs() > 1e-6 {
                let t = (point - origin).dot(normal) / denominator;
                let to = origin + direction * t.max(0.0);
                drag_to(session, drag.held, point, to);
                if drag.held != Held::Cloth {
                    drag.plane_point = Some(to);
                }
            }
        }
        if drag.plane_point.is_some() && ctx.input(|i| i.pointer.primary_released()) {
            if drag.held == Held::Cloth {
                session.sim.release();
            }
            drag.plane_point = None;
        }
    } else if response.dragged_by(PointerButton::Primary) && !ctx.input(|i| i.modifiers.shift) {
        let d = response.drag_delta();
        session.view.camera.orbit(Vec2::new(d.x, d.y) * 0.008);
    }
    let panning = response.dragged_by(PointerButton::Middle)
        || (!session.grab_mode && response.dragged_by(PointerButton::Secondary))
        || (response.dragged_by(PointerButton::Primary) && ctx.input(|i| i.modifiers.shift));
    if panning {
        let d = response.drag_delta();
        session.view.camera.pan(Vec2::new(d.x, d.y) / size.y.max(1.0));
    }
    if response.hovered() {
        let scroll = ctx.input(|i| i.smooth_scroll_delta.y);
        if scroll != 0.0 {
            session.view.camera.zoom((-scroll * 0.0015).exp());
        }
    }
}
