//! Greedy graph colouring of springs: springs of one colour share no particle, so a
//! Gauss-Seidel sweep over one colour can run in parallel and still give the sequential result.

use crate::spring::Spring;

/// Springs grouped so that no two springs in a group touch the same particle.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Colouring {
    /// Spring indices, colour after colour.
    pub order: Vec<u32>,
    /// `order[ranges[c]..ranges[c + 1]]` holds colour `c`.
    pub ranges: Vec<u32>,
}

impl Colouring {
    /// Colours `springs` greedily in index order (first colour not used at either end).
    ///
    /// Builders emit springs in regular families (e.g. all horizontal structural springs), for
    /// which this greedy pass yields the minimal 2 colours per family on a grid.
    pub fn greedy(particle_count: usize, springs: &[Spring]) -> Self {
        // Bit set of colours used per particle; cloth graphs need far fewer than 64 colours, and
        // springs that would need more go into an overflow colour handled sequentially.
        let mut used = vec![0u64; particle_count];
        let mut colour_of = Vec::with_capacity(springs.len());
        let mut colour_count = 0usize;
        for s in springs {
            let busy = used[s.a as usize] | used[s.b as usize];
            let colour = (!busy).trailing_zeros().min(63) as usize;
            if colour < 63 {
                used[s.a as usize] |= 1 << colour;
                used[s.b as usize] |= 1 << colour;
            }
            colour_of.push(colour);
            colour_count = colour_count.max(colour + 1);
        }
        let mut ranges = vec![0u32; colour_count + 1];
        for &c in &colour_of {
            ranges[c + 1] += 1;
        }
        for c in 0..colour_count {
            ranges[c + 1] += ranges[c];
        }
        let mut fill = ranges.clone();
        let mut order = vec![0u32; springs.len()];
        for (i, &c) in colour_of.iter().enumerate() {
            order[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
        Colouring { order, ranges }
    }

    /// The same colours for springs reordered by [`Colouring::order`]: colour `c` is then the
    /// contiguous run `ranges[c]..ranges[c + 1]`.
    pub fn sorted(&self) -> Self {
        Colouring { order: (0..self.order.len() as u32).collect(), ranges: self.ranges.clone() }
    }

    /// Number of colours.
    pub fn colour_count(&self) -> usize {
        self.ranges.len().saturating_sub(1)
    }

    /// The spring indices of colour `c`.
    pub fn colour(&self, c: usize) -> &[u32] {
        &self.order[self.ranges[c] as usize..self.ranges[c + 1] as usize]
    }

    /// True for the overflow colour (index 63), whose springs may share particles.
    pub fn is_overflow(c: usize) -> bool {
        c == 63
    }
}
