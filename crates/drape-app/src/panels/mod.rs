//! The control panel, one section per file.

pub mod cloth;
pub mod colliders;
pub mod light;
pub mod scenes;
pub mod simulation;
pub mod wind;

use drape_sim::glam::Vec3;
use egui::Ui;

/// Edits a vector with three drag values within ±`limit`.
pub fn vec3_edit(ui: &mut Ui, label: &str, v: &mut Vec3, limit: f32) -> bool {
    let mut changed = false;
    ui.horizontal(|ui| {
        let label = ui.label(label);
        for (axis, c) in ["x", "y", "z"].iter().zip([&mut v.x, &mut v.y, &mut v.z]) {
            let value = egui::DragValue::new(c).speed(0.01).range(-limit..=limit).prefix(format!("{axis} ")).max_decimals(3);
            changed |= ui.add(value).labelled_by(label.id).changed();
        }
    });
    changed
}

/// A slider with a stated range and unit.
pub fn slider(ui: &mut Ui, label: &str, value: &mut f32, range: std::ops::RangeInclusive<f32>, unit: &str, logarithmic: bool) -> bool {
    let hover = format!("{label}: {} to {} {unit}", range.start(), range.end());
    ui.add(
        egui::Slider::new(value, range)
            .text(label)
            .suffix(format!(" {unit}"))
            .logarithmic(logarithmic)
            .clamping(egui::SliderClamping::Always),
    )
    .on_hover_text(hover)
    .changed()
}
