//! Samples held by step number until every input of a step is there: stale ones (older than
//! the step being waited for) are discarded, future ones kept.

use std::collections::VecDeque;

use crate::Record;

/// The pending samples of one input, in the order of their header's step. The first sample of
/// a step wins; later ones of the same step are counted as duplicates and dropped. Samples
/// mostly come in step order and are taken from the front; the buffer keeps its memory, so
/// that a step allocates nothing.
#[derive(Debug)]
pub struct StepBuffer<T> {
    /// Sorted by step, one sample per step.
    pending: VecDeque<T>,
    duplicates: u64,
    stale: u64,
}

impl<T> Default for StepBuffer<T> {
    fn default() -> Self {
        Self { pending: VecDeque::new(), duplicates: 0, stale: 0 }
    }
}

impl<T: Record> StepBuffer<T> {
    /// Holds `sample` unless its step is before `next` (then it is counted as stale) or already
    /// held (counted as a duplicate).
    pub fn push(&mut self, sample: T, next: Option<u64>) {
        let step = sample.header().step;
        if next.is_some_and(|n| step < n) {
            self.stale += 1;
            return;
        }
        match self.find(step) {
            Ok(_) => self.duplicates += 1,
            Err(at) => self.pending.insert(at, sample),
        }
    }

    /// Where the sample of `step` is held, or where it would go.
    fn find(&self, step: u64) -> Result<usize, usize> {
        self.pending.binary_search_by_key(&step, |s| s.header().step)
    }

    /// The earliest step held.
    pub fn first_step(&self) -> Option<u64> {
        self.pending.front().map(|s| s.header().step)
    }

    /// Whether a sample of `step` is held.
    pub fn has(&self, step: u64) -> bool {
        self.find(step).is_ok()
    }

    /// How many samples are held.
    pub fn len(&self) -> usize {
        self.pending.len()
    }

    /// Whether none is held.
    pub fn is_empty(&self) -> bool {
        self.pending.is_empty()
    }

    /// The sample of `step`, if held (left in place).
    pub fn get(&self, step: u64) -> Option<&T> {
        self.find(step).ok().map(|i| &self.pending[i])
    }

    /// Removes and returns the sample of `step`, discarding every older one.
    pub fn take(&mut self, step: u64) -> Option<T> {
        while self.first_step().is_some_and(|oldest| oldest < step) {
            self.pending.pop_front();
            self.stale += 1;
        }
        self.pending.pop_front_if(|s| s.header().step == step)
    }

    /// Samples dropped for being older than the step waited for.
    pub fn stale(&self) -> u64 {
        self.stale
    }

    /// Samples dropped for repeating a step already held.
    pub fn duplicates(&self) -> u64 {
        self.duplicates
    }
}

/// The step all inputs can serve next: the latest of their earliest held steps (no input
/// holds anything older that could still be completed), if every input holds it.
pub fn ready_step(firsts: &[Option<u64>], has: impl Fn(u64) -> bool) -> Option<u64> {
    let mut candidate = None;
    for first in firsts {
        candidate = candidate.max(Some((*first)?));
    }
    let candidate = candidate?;
    has(candidate).then_some(candidate)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Header, Tick};

    fn tick(step: u64) -> Tick {
        Tick { header: Header { step, ..Header::default() }, ..Tick::default() }
    }

    #[test]
    fn stale_samples_are_dropped_and_future_ones_kept() {
        let mut b = StepBuffer::default();
        b.push(tick(5), Some(6));
        b.push(tick(8), Some(6));
        b.push(tick(7), Some(6));
        b.push(tick(7), Some(6));
        assert_eq!((b.stale(), b.duplicates()), (1, 1));
        assert_eq!(b.first_step(), Some(7));
        assert_eq!(b.take(8).map(|t| t.header.step), Some(8));
        assert_eq!(b.stale(), 2, "step 7 is older than the step taken");
        assert_eq!(b.first_step(), None);
    }

    #[test]
    fn samples_out_of_order_are_held_in_step_order() {
        let mut b = StepBuffer::default();
        for step in [9, 4, 7, 4, 12, 7] {
            b.push(tick(step), None);
        }
        assert_eq!((b.len(), b.duplicates()), (4, 2));
        assert_eq!(b.first_step(), Some(4));
        assert!(b.has(12) && !b.has(8));
        assert_eq!(b.get(7).map(|t| t.header.step), Some(7));
        assert!(b.take(8).is_none(), "no sample of step 8");
        assert_eq!(b.stale(), 2, "steps 4 and 7 are older than the step taken");
        assert_eq!(b.take(9).map(|t| t.header.step), Some(9));
        assert_eq!(b.first_step(), Some(12));
    }

    #[test]
    fn ready_step_needs_every_input() {
        let mut a = StepBuffer::default();
        let mut b = StepBuffer::default();
        a.push(tick(3), None);
        a.push(tick(4), None);
        b.push(tick(4), None);
        let firsts = [a.first_step(), b.first_step()];
        assert_eq!(ready_step(&firsts, |k| a.has(k) && b.has(k)), Some(4));
        let empty = StepBuffer::<Tick>::default();
        let firsts = [a.first_step(), empty.first_step()];
        assert_eq!(ready_step(&firsts, |k| a.has(k) && empty.has(k)), None);
        b.take(4);
        b.push(tick(5), None);
        let firsts = [a.first_step(), b.first_step()];
        assert_eq!(ready_step(&firsts, |k| a.has(k) && b.has(k)), None, "a lacks step 5");
    }
}
