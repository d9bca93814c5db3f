//! A hue wheel: a ring of hues to drag around, with the chosen colour in the middle.

use egui::ecolor::Hsva;
use egui::{Color32, Mesh, Pos2, Response, Sense, Shape, Stroke, Ui, Vec2};

/// Shows a hue wheel of `diameter` points editing the hue of linear-RGB `color` (saturation
/// and value are kept; a grey gets full saturation once a hue is picked).
pub fn hue_wheel(ui: &mut Ui, color: &mut [f32; 3], diameter: f32) -> Response {
    let (rect, mut response) = ui.allocate_exact_size(Vec2::splat(diameter), Sense::click_and_drag());
    let centre = rect.center();
    let outer = diameter / 2.0;
    let inner = outer * 0.68;
    let mut hsva = Hsva::from_rgb(*color);
    if let Some(pos) = response.interact_pointer_pos() {
        let d = pos - centre;
        if d.length() > inner * 0.5 {
            hsva.h = (d.y.atan2(d.x) / std::f32::consts::TAU).rem_euclid(1.0);
            if hsva.s < 0.05 {
                hsva.s = 1.0;
            }
            hsva.v = hsva.v.max(0.2);
            *color = hsva.to_rgb();
            response.mark_changed();
        }
    }
    if ui.is_rect_visible(rect) {
        let painter = ui.painter();
        let mut mesh = Mesh::default();
        const STEPS: usize = 72;
        for k in 0..=STEPS {
            let h = k as f32 / STEPS as f32;
            let angle = h * std::f32::consts::TAU;
            let dir = Vec2::new(angle.cos(), angle.sin());
            let c: Color32 = Hsva::new(h, 1.0, 1.0, 1.0).into();
            mesh.colored_vertex(centre + dir * inner, c);
            mesh.colored_vertex(centre + dir * outer, c);
            if k > 0 {
                let i = (2 * k) as u32;
                mesh.add_triangle(i - 2, i - 1, i);
                mesh.add_triangle(i - 1, i + 1, i);
            }
        }
        painter.add(Shape::mesh(mesh));
        let chosen: Color32 = Hsva::from_rgb(*color).into();
        painter.circle(centre, inner * 0.8, chosen, Stroke::new(1.0, ui.visuals().widgets.noninteractive.fg_stroke.color));
        let angle = hsva.h * std::f32::consts::TAU;
        let marker = centre + Vec2::new(angle.cos(), angle.sin()) * (inner + outer) / 2.0;
        painter.circle_stroke(Pos2::new(marker.x, marker.y), (outer - inner) * 0.45, Stroke::new(2.0, Color32::WHITE));
    }
    response.on_hover_text("Drag around the ring to choose the light's hue")
}
