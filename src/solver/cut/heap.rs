//! The max-heap of a cut (Walter et al. 2005, §4.3: refine the node with the largest error
//! bound first), shared by Lightcuts, Multidimensional Lightcuts and the spot-light cut.
//!
//! The heap holds `bound bits << 32 | slot` keys: a non-negative f32 orders like its bits,
//! so comparisons are plain integer ones, and a NaN bound sorts as +∞ (refined first).
//! `slot` indexes `entries`, whose freed slots are reused, so a cut allocates nothing once
//! its buffers have grown. Ties go to the higher slot, which is deterministic.

use std::collections::BinaryHeap;

/// Entries of type `E` keyed by their error bound (largest first).
#[derive(Clone, Debug, Default)]
pub struct CutHeap<E> {
    heap: BinaryHeap<u64>,
    entries: Vec<E>,
    free: Vec<u32>,
}

impl<E: Copy> CutHeap<E> {
    pub fn new() -> CutHeap<E> {
        CutHeap {
            heap: BinaryHeap::new(),
            entries: Vec::new(),
            free: Vec::new(),
        }
    }

    #[inline]
    fn key(bound: f32, slot: u32) -> u64 {
        let bits = if bound.is_nan() {
            f32::INFINITY.to_bits()
        } else {
            bound.to_bits()
        };
        (u64::from(bits) << 32) | u64::from(slot)
    }

    /// Adds `e` with error bound `bound` (≥ 0, or NaN); returns its slot.
    #[inline]
    pub fn push(&mut self, bound: f32, e: E) -> u32 {
        let slot = self.park(e);
        self.heap.push(Self::key(bound, slot));
        slot
    }

    /// Stores `e` in a slot without entering it in the ordering (a node kept aside until
    /// [`Self::unpark`]); returns its slot.
    #[inline]
    pub fn park(&mut self, e: E) -> u32 {
        match self.free.pop() {
            Some(s) => {
                self.entries[s as usize] = e;
                s
            }
            None => {
                self.entries.push(e);
                (self.entries.len() - 1) as u32
            }
        }
    }

    /// Enters the parked entry in `slot` in the ordering with bound `bound`.
    #[inline]
    pub fn unpark(&mut self, slot: u32, bound: f32) {
        self.heap.push(Self::key(bound, slot));
    }

    /// The entry in `slot`.
    #[inline]
    pub fn entry(&self, slot: u32) -> &E {
        &self.entries[slot as usize]
    }

    /// Replaces the entry with the largest bound by `e` (bound `bound`) in its slot, which
    /// it returns: a refinement's pop and first push in one sift. `None` when empty.
    #[inline]
    pub fn replace_top(&mut self, bound: f32, e: E) -> Option<u32> {
        let mut top = self.heap.peek_mut()?;
        let slot = (*top & 0xffff_ffff) as u32;
        self.entries[slot as usize] = e;
        *top = Self::key(bound, slot);
        Some(slot)
    }

    /// The entry in `slot` (one returned by [`Self::push`] or [`Self::replace_top`] and
    /// still in the heap), to update what the ordering does not depend on.
    #[inline]
    pub fn entry_mut(&mut self, slot: u32) -> &mut E {
        &mut self.entries[slot as usize]
    }

    /// The entry with the largest bound.
    #[inline]
    pub fn peek(&self) -> Option<E> {
        self.heap
            .peek()
            .map(|&k| self.entries[(k & 0xffff_ffff) as usize])
    }

    /// Removes the entry with the largest bound.
    #[inline]
    pub fn pop(&mut self) {
        if let Some(k) = self.heap.pop() {
            self.free.push((k & 0xffff_ffff) as u32);
        }
    }

    pub fn clear(&mut self) {
        self.heap.clear();
        self.entries.clear();
        self.free.clear();
    }

    pub fn len(&self) -> usize {
        self.heap.len()
    }

    pub fn is_empty(&self) -> bool {
        self.heap.is_empty()
    }

    /// The entries in the heap, in no particular (but deterministic) order.
    pub fn iter(&self) -> impl Iterator<Item = &E> + '_ {
        self.heap
            .iter()
            .map(|&k| &self.entries[(k & 0xffff_ffff) as usize])
    }
}

#[cfg(test)]
mod tests {
    use super::CutHeap;

    #[test]
    fn pops_largest_bound_first_and_reuses_slots() {
        let mut h = CutHeap::new();
        for (b, v) in [(0.5f32, 1u32), (2.0, 2), (f32::NAN, 3), (1.0, 4)] {
            h.push(b, v);
        }
        let mut order = Vec::new();
        while let Some(v) = h.peek() {
            order.push(v);
            h.pop();
        }
        assert_eq!(order, [3, 2, 4, 1]);
        // Replacing the top re-sorts it among the others and keeps its slot.
        for (b, v) in [(0.5f32, 1u32), (2.0, 2), (1.0, 4)] {
            h.push(b, v);
        }
        let s = h.replace_top(0.75, 5).expect("non-empty");
        *h.entry_mut(s) = 6;
        let mut order = Vec::new();
        while let Some(v) = h.peek() {
            order.push(v);
            h.pop();
        }
        assert_eq!(order, [4, 6, 1]);
        assert_eq!(h.replace_top(1.0, 9), None);
        h.push(0.25, 7);
        assert_eq!(h.len(), 1);
        assert_eq!(h.iter().copied().collect::<Vec<_>>(), [7]);
        h.clear();
        assert!(h.is_empty() && h.peek().is_none());
    }
}
