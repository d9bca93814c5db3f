//! Particle-to-element incidence in compressed-row form.
//!
//! Forces are computed per element (spring or triangle) into a buffer and then *gathered* per
//! particle through this table, so that particles can be processed in parallel without atomics
//! and in a fixed order (bit-identical results whatever the thread count).

/// For each particle, the elements touching it; `entries[offsets[i]..offsets[i + 1]]`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Incidence {
    offsets: Vec<u32>,
    entries: Vec<Entry>,
}

/// One element touching a particle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Entry {
    /// Element index.
    pub element: u32,
    /// The particle's slot in the element (0 = first particle, 1 = second, ...).
    pub slot: u8,
}

impl Incidence {
    /// Builds the table for `particle_count` particles from each element's particle list.
    pub fn build<const K: usize>(particle_count: usize, elements: impl Iterator<Item = [u32; K]> + Clone) -> Self {
        let mut counts = vec![0u32; particle_count + 1];
        for element in elements.clone() {
            for &p in &element {
                counts[p as usize + 1] += 1;
            }
        }
        for i in 0..particle_count {
            counts[i + 1] += counts[i];
        }
        let offsets = counts;
        let mut fill = offsets.clone();
        let mut entries = vec![Entry { element: 0, slot: 0 }; *offsets.last().unwrap_or(&0) as usize];
        for (e, element) in elements.enumerate() {
            for (slot, &p) in element.iter().enumerate() {
                let at = &mut fill[p as usize];
                entries[*at as usize] = Entry { element: e as u32, slot: slot as u8 };
                *at += 1;
            }
        }
        Incidence { offsets, entries }
    }

    /// The elements touching particle `i`.
    #[inline]
    pub fn of(&self, i: usize) -> &[Entry] {
        &self.entries[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }

    /// Number of particles covered.
    pub fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// True when no particle is covered.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn incidence_lists_every_element_of_every_particle() {
        let springs = [[0u32, 1], [1, 2], [0, 2]];
        let table = Incidence::build(3, springs.iter().copied());
        assert_eq!(table.of(0), &[Entry { element: 0, slot: 0 }, Entry { element: 2, slot: 0 }]);
        assert_eq!(table.of(1), &[Entry { element: 0, slot: 1 }, Entry { element: 1, slot: 0 }]);
        assert_eq!(table.of(2), &[Entry { element: 1, slot: 1 }, Entry { element: 2, slot: 1 }]);
    }
}
