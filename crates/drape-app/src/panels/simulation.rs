//! Simulation: run controls, integrator, step, read-outs and the energy plot.

use drape_sim::IntegratorKind;
use egui::Ui;
use egui_plot::{Legend, Line, Plot, PlotPoints};

use crate::session::Session;

/// Frame statistics measured by the app.
#[derive(Clone, Copy, Debug, Default)]
pub struct FrameStats {
    /// Frames per second.
    pub fps: f32,
    /// Milliseconds to render the viewport.
    pub render_ms: f32,
}

/// The Simulation section.
pub fn ui(ui: &mut Ui, session: &mut Session, stats: FrameStats) {
    ui.horizontal(|ui| {
        let label = if session.paused { "Resume" } else { "Pause" };
        if ui.button(label).on_hover_text("Space").clicked() {
            session.paused = !session.paused;
        }
        if ui.add_enabled(session.paused, egui::Button::new("Step")).on_hover_text("One step while paused").clicked() {
            session.step_once();
        }
        if ui.button("Reset").on_hover_text("R").clicked() {
            session.reset();
        }
    });
    let mut kind = session.sim.integrator();
    egui::ComboBox::from_label("Integrator").selected_text(kind.name()).show_ui(ui, |ui| {
        for k in IntegratorKind::ALL {
            ui.selectable_value(&mut kind, k, k.name());
        }
    });
    if kind != session.sim.integrator() {
        session.sim.set_integrator(kind);
    }
    ui.horizontal(|ui| {
        let label = ui.label("Time step");
        ui.add(egui::DragValue::new(&mut session.dt).speed(0.0001).range(0.00001..=0.05).suffix(" s").max_decimals(5))
            .labelled_by(label.id)
            .on_hover_text("Integration step: 0.00001 to 0.05 s");
    });
    let adaptive = kind == IntegratorKind::AdaptiveEuler;
    let explicit = matches!(kind, IntegratorKind::ForwardEuler | IntegratorKind::SymplecticEuler);
    ui.add_enabled_ui(!adaptive, |ui| {
        ui.horizontal(|ui| {
            let params = &mut session.sim.params;
            if explicit {
                ui.checkbox(&mut params.auto_substeps, "Auto")
                    .on_hover_text("Take the substeps the stability bound asks for (at least the count)");
            }
            let label = ui.label(if params.auto_substeps || !explicit { "Substeps (least)" } else { "Substeps" });
            ui.add(egui::DragValue::new(&mut params.substeps).range(1..=10_000))
                .labelled_by(label.id)
                .on_hover_text("Substeps per step: 1 to 10000");
            if kind == IntegratorKind::Xpbd {
                let label = ui.label("Iterations");
                ui.add(egui::DragValue::new(&mut params.iterations).range(1..=100))
                    .labelled_by(label.id)
                    .on_hover_text("XPBD sweeps per substep: 1 to 100");
            }
        });
        if kind == IntegratorKind::Xpbd {
            ui.checkbox(&mut session.sim.params.tethers, "Tethers to pins")
                .on_hover_text("Long-range attachments: no particle drifts further from a pin than the cloth between them allows");
        }
    });
    if kind == IntegratorKind::Bdf2 {
        ui.horizontal(|ui| {
            let params = &mut session.sim.params;
            let label = ui.label("Tolerance");
            ui.add(egui::DragValue::new(&mut params.tolerance).speed(0.0001).range(1e-5..=0.1).max_decimals(5))
                .labelled_by(label.id)
                .on_hover_text(
                    "Error a step may leave: strain, and position relative to the step's motion ×10 (0.00001 to 0.1; see the README)",
                );
            let label = ui.label("Max iterations");
            ui.add(egui::DragValue::new(&mut params.max_iterations).range(1..=100))
                .labelled_by(label.id)
                .on_hover_text("Newton iterations per substep before taking more substeps: 1 to 100");
        });
    }
    let last = session.sim.last_stats();
    match kind {
        IntegratorKind::Bdf2 => {
            let met = last.residual <= session.sim.params.tolerance;
            let text = format!(
                "Last step: {} substeps, {} Newton / {} CG iterations, estimated error {:.1e}{}",
                last.substeps,
                last.iterations,
                last.linear_iterations,
                last.residual,
                if met { "" } else { " (above tolerance)" }
            );
            ui.label(text);
        }
        IntegratorKind::Xpbd => {
            let params = &session.sim.params;
            let at_most = session.sim.substep_factor() >= session.sim.most_substep_factor();
            let verdict = match () {
                _ if last.residual <= params.tolerance => "",
                _ if !params.xpbd_adapts() => " (above tolerance: substeps \"auto\" or bdf2 meet it)",
                _ if !at_most => " (above tolerance: taking more substeps)",
                _ => " (above tolerance at its most substeps: bdf2 meets it)",
            };
            let text = format!("Last step: {} substeps; strain error {:.1e} against the material{verdict}", last.substeps, last.residual);
            ui.label(text).on_hover_text(
                "Measured every few steps: how far one backward Euler Newton correction would still move \
                 the strain of XPBD's cloth (the tolerance's measure)",
            );
        }
        IntegratorKind::BackwardEuler => {
            ui.label(format!("Last step: {} substeps, {} CG iterations, residual {:.1e}", last.substeps, last.iterations, last.residual));
        }
        _ => {
            ui.label(format!("Last step: {} substeps", last.substeps));
        }
    }
    ui.separator();
    let m = &session.sim.model;
    egui::Grid::new("readouts").num_columns(2).show(ui, |ui| {
        ui.label("Frame rate");
        ui.label(format!("{:.0} fps", stats.fps));
        ui.end_row();
        ui.label("Physics / frame");
        let threads = rayon::current_num_threads();
        ui.label(format!("{:.2} ms on {threads} thread{}", session.physics_ms, if threads == 1 { "" } else { "s" }));
        ui.end_row();
        ui.label("Render / frame");
        ui.label(format!("{:.2} ms", stats.render_ms));
        ui.end_row();
        ui.label("Speed");
        ui.label(if session.paused { "paused".to_string() } else { format!("{:.2}× real time", session.speed) });
        ui.end_row();
        ui.label("Simulated time");
        ui.label(format!("{:.2} s", session.sim.time()));
        ui.end_row();
        ui.label("Particles / springs / triangles");
        ui.label(format!("{} / {} / {}", m.particle_count(), m.springs.len(), m.triangles.len()));
        ui.end_row();
        ui.label("Largest stretch");
        ui.label(format!("{:.2} %", 100.0 * session.sim.diagnostics().max_stretch));
        ui.end_row();
    });
    let h = &session.history;
    Plot::new("energy").height(130.0).legend(Legend::default()).allow_scroll(false).allow_drag(false).show(ui, |plot| {
        plot.line(Line::new("kinetic", PlotPoints::Borrowed(&h.kinetic)));
        plot.line(Line::new("gravitational", PlotPoints::Borrowed(&h.gravitational)));
        plot.line(Line::new("elastic", PlotPoints::Borrowed(&h.elastic)));
        plot.line(Line::new("total", PlotPoints::Borrowed(&h.total)));
    });
    ui.small("Energy, J (gravitational and total relative to the start)");
}
