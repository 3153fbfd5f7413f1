//! Component faults and refused commands on the terminal as they happen: the first [`SHOWN`]
//! of each instance in full, the rest counted and the counts told when the run ends (every
//! fault is on `/event` in the run's MCAP file).

use sim::InstanceId;
use std::collections::BTreeMap;

/// Faults of one instance shown in full.
pub const SHOWN: u32 = 3;

/// The faults told so far, per instance.
#[derive(Debug, Default)]
pub struct FaultEcho {
    seen: BTreeMap<InstanceId, u32>,
}

impl FaultEcho {
    /// Tells fault `text` of `subject` on stderr, unless [`SHOWN`] of its faults were told.
    pub fn echo(&mut self, subject: InstanceId, text: &str) {
        let seen = self.seen.entry(subject).or_default();
        *seen += 1;
        if *seen <= SHOWN {
            eprintln!("fault: {text}");
        } else if *seen == SHOWN + 1 {
            eprintln!("fault: instance {subject} has more faults: counted, told at the end");
        }
    }

    /// Tells how many faults of each instance were not shown.
    pub fn tell_counts(&self) {
        for (subject, seen) in self.seen.iter().filter(|(_, seen)| **seen > SHOWN) {
            eprintln!(
                "fault: instance {subject} had {seen} faults, {} not shown (all are on /event)",
                seen - SHOWN
            );
        }
    }
}
