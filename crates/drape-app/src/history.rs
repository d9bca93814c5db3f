//! Energy over the last seconds, for the plot; fixed capacity, no allocation once full.

use drape_sim::Simulation;
use egui_plot::PlotPoint;

/// Rolling series of kinetic, gravitational and elastic energy against time.
pub struct History {
    capacity: usize,
    /// Kinetic energy, J.
    pub kinetic: Vec<PlotPoint>,
    /// Gravitational energy relative to the first sample, J.
    pub gravitational: Vec<PlotPoint>,
    /// Elastic energy, J.
    pub elastic: Vec<PlotPoint>,
    /// Total relative to the first sample, J.
    pub total: Vec<PlotPoint>,
    reference: Option<f64>,
    every: u64,
    counter: u64,
}

impl History {
    /// Keeps `capacity` samples.
    pub fn new(capacity: usize) -> Self {
        let v = || Vec::with_capacity(capacity);
        History { capacity, kinetic: v(), gravitational: v(), elastic: v(), total: v(), reference: None, every: 4, counter: 0 }
    }

    /// Forgets everything (after reset or rebuild).
    pub fn clear(&mut self) {
        for s in [&mut self.kinetic, &mut self.gravitational, &mut self.elastic, &mut self.total] {
            s.clear();
        }
        self.reference = None;
        self.counter = 0;
    }

    /// Samples every few steps.
    pub fn record(&mut self, sim: &Simulation) {
        self.counter += 1;
        if !self.counter.is_multiple_of(self.every) {
            return;
        }
        let d = sim.diagnostics();
        let reference = *self.reference.get_or_insert(d.gravitational_energy);
        let t = sim.time();
        let samples = [d.kinetic_energy, d.gravitational_energy - reference, d.elastic_energy, d.total_energy() - reference];
        for (series, value) in [&mut self.kinetic, &mut self.gravitational, &mut self.elastic, &mut self.total].into_iter().zip(samples) {
            if series.len() == self.capacity {
                series.remove(0);
            }
            series.push(PlotPoint::new(t, value));
        }
    }
}
