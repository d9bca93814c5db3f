//! Linearised backward Euler (Baraff & Witkin 1998, "Large steps in cloth simulation").

use glam::{Mat3, Vec3};

use super::{IntegrationParameters, Integrator, IntegratorKind, StepStats};
use crate::contact;
use crate::control::Control;
use crate::forces::spring::{SpringFrame, damping_block, stiffness_block};
use crate::forces::{self, ForceBuffers, ForceSet};
use crate::model::Model;
use crate::parallel;
use crate::solver::cg::{self, CgWorkspace, Problem};
use crate::solver::{BlockSystem, Row};
use crate::state::State;

/// One Newton step of implicit Euler per substep:
///
/// (M − h ∂f/∂v − h² ∂f/∂x) Δv = h (f(x, v) + h ∂f/∂x v), then v += Δv, x += h v.
///
/// ∂f/∂x holds the spring stiffness blocks (exact when stretched, transverse part clamped
/// when compressed, see [`stiffness_block`]) and the grab spring; ∂f/∂v the exact spring
/// damping blocks kd e eᵀ, the viscous air damping and the grab damper. The position
/// derivative of the damping force is non-symmetric and, as in Baraff & Witkin, left out;
/// aerodynamic drag is treated explicitly. Fixed particles are constraints (Δv = 0 rows
/// removed). The system is solved by block-Jacobi preconditioned CG, warm-started from the
/// previous Δv, to a residual of `cg_tolerance` relative to ‖b‖ or to the impulse gravity
/// gives in one substep (h ‖M g‖), whichever is larger: the velocity error per substep is
/// then at most about `cg_tolerance` · h g.
#[derive(Debug, Default)]
pub struct BackwardEuler {
    buffers: ForceBuffers,
    system: BlockSystem,
    /// K_s (v_a − v_b) per spring, for the right-hand side.
    stiffness_times_velocity: Vec<Vec3>,
    rhs: Vec<Vec3>,
    dv: Vec<Vec3>,
    cg: CgWorkspace,
}

impl Integrator for BackwardEuler {
    fn kind(&self) -> IntegratorKind {
        IntegratorKind::BackwardEuler
    }

    fn step(&mut self, model: &Model, state: &mut State, control: &Control, params: &IntegrationParameters, dt: f32) -> StepStats {
        let substeps = params.substeps.max(1);
        let h = dt / substeps as f32;
        let mut stats = StepStats { substeps, ..StepStats::default() };
        for _ in 0..substeps {
            let result = self.substep(model, state, control, params, h);
            stats.iterations += result.iterations;
            stats.residual = stats.residual.max(result.relative_residual);
        }
        stats
    }
}

/// ‖M g‖ over the free particles: the scale of the forces the solve balances.
fn gravity_force_norm(model: &Model) -> f64 {
    let g2 = model.environment.gravity.length_squared() as f64;
    let m2: f64 = model.mass.iter().zip(&model.fixed).filter(|(_, f)| !**f).map(|(&m, _)| (m as f64) * (m as f64)).sum();
    (g2 * m2).sqrt()
}

impl BackwardEuler {
    fn substep(&mut self, model: &Model, state: &mut State, control: &Control, params: &IntegrationParameters, h: f32) -> cg::CgResult {
        let n = model.particle_count();
        self.system.fit(n, model.springs.len());
        self.stiffness_times_velocity.resize(model.springs.len(), Vec3::ZERO);
        self.rhs.resize(n, Vec3::ZERO);
        self.dv.resize(n, Vec3::ZERO);

        forces::accumulate(model, &state.positions, &state.velocities, control, ForceSet::ALL, &mut self.buffers);
        self.assemble_springs(model, state, h);
        self.assemble_rows(model, state, control, h);

        let problem =
            Problem { system: &self.system, incidence: model.spring_incidence(), springs: &model.springs, constrained: &model.fixed };
        parallel::for_each_mut(&mut self.dv, |i, dv| {
            if model.fixed[i] {
                *dv = Vec3::ZERO;
            }
        });
        let reference = h as f64 * gravity_force_norm(model);
        let result = cg::solve(&problem, &self.rhs, &mut self.dv, params.cg_tolerance, reference, params.cg_max_iterations, &mut self.cg);

        let dv = &self.dv;
        parallel::for_each_mut2(&mut state.positions, &mut state.velocities, |i, x, v| {
            *v += dv[i];
            *x += *v * h;
        });
        contact::resolve(&model.environment, &model.fixed, &mut state.positions, &mut state.velocities, super::resting_speed(model, h));
        result
    }

    /// Per spring: B_s = h D_s + h² K_s and K_s (v_a − v_b).
    fn assemble_springs(&mut self, model: &Model, state: &State, h: f32) {
        let (x, v) = (&state.positions, &state.velocities);
        let materials = model.materials;
        let springs = &model.springs;
        parallel::for_each_mut2(&mut self.system.coupling, &mut self.stiffness_times_velocity, |s, block, kv| {
            let sp = springs[s];
            let (a, b) = (sp.a as usize, sp.b as usize);
            let m = materials.get(sp.kind);
            let frame = SpringFrame::new(x[a], x[b]);
            let k = stiffness_block(frame, sp.rest, m.stiffness);
            *block = damping_block(frame, m.damping) * h + k * (h * h);
            *kv = k * (v[a] - v[b]);
        });
    }

    /// Per particle: diagonal block, its inverse, and the right-hand side.
    fn assemble_rows(&mut self, model: &Model, state: &State, control: &Control, h: f32) {
        let incidence = model.spring_incidence();
        let (coupling, kv, force) = (&self.system.coupling, &self.stiffness_times_velocity, &self.buffers.total);
        let v = &state.velocities;
        let air = model.environment.air.damping;
        parallel::for_each_mut2(&mut self.system.rows, &mut self.rhs, |i, row, rhs| {
            if model.fixed[i] {
                *row = Row::default();
                *rhs = Vec3::ZERO;
                return;
            }
            let m = model.mass[i];
            let mut diagonal = Mat3::from_diagonal(Vec3::splat(m * (1.0 + h * air)));
            let mut jacobian_v = Vec3::ZERO; // (∂f/∂x · v)_i
            for e in incidence.of(i) {
                diagonal += coupling[e.element as usize];
                let kv = kv[e.element as usize];
                jacobian_v += if e.slot == 0 { -kv } else { kv };
            }
            if let Some(g) = control.grab.filter(|g| g.particle as usize == i) {
                diagonal += Mat3::from_diagonal(Vec3::splat(h * g.damping + h * h * g.stiffness));
                jacobian_v -= g.stiffness * v[i];
            }
            *row = Row { diagonal, inverse: diagonal.inverse() };
            *rhs = h * (force[i] + h * jacobian_v);
        });
    }
}
