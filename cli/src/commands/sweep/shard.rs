//! A shard of a sweep (`--shard I/K`): the run indices `i` with `i mod K = I`. Interleaving
//! spreads the slow and the fast seeds evenly over the shards, and a run's variation depends on
//! its index alone, so the layout never changes a number.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// Shard `index` of `count` (`0 <= index < count`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// Which shard, from 0.
    pub index: u64,
    /// How many shards the sweep is split into.
    pub count: u64,
}

impl Shard {
    /// The whole sweep as one shard.
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// Whether run index `i` belongs to this shard.
    pub fn contains(self, i: u64) -> bool {
        i % self.count == self.index
    }

    /// The run indices of this shard among `0..runs`, in order.
    pub fn indices(self, runs: u64) -> impl Iterator<Item = u64> {
        (self.index..runs).step_by(self.count as usize)
    }

    /// Whether this is the whole sweep.
    pub fn is_whole(self) -> bool {
        self.count == 1
    }
}

impl FromStr for Shard {
    type Err = String;

    /// Parses `I/K`, for example `3/8` (the fourth of eight shards).
    fn from_str(s: &str) -> Result<Self, String> {
        let (i, k) = s.split_once('/').ok_or_else(|| format!("`{s}` is not I/K (e.g. 0/4)"))?;
        let number = |part: &str, what: &str| {
            part.trim()
                .parse::<u64>()
                .map_err(|e| format!("`{s}`: the {what} `{part}` is not a whole number: {e}"))
        };
        let (index, count) = (number(i, "shard index")?, number(k, "shard count")?);
        if count == 0 || index >= count {
            return Err(format!("`{s}`: the shard index must lie in 0..{count} and K be >= 1"));
        }
        Ok(Shard { index, count })
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_indices() {
        let shards: Vec<Shard> = (0..3).map(|index| Shard { index, count: 3 }).collect();
        let mut all: Vec<u64> = shards.iter().flat_map(|s| s.indices(10)).collect();
        all.sort_unstable();
        assert_eq!(all, (0..10).collect::<Vec<_>>());
        assert!(shards[1].indices(10).all(|i| shards[1].contains(i) && !shards[0].contains(i)));
        assert_eq!(Shard::WHOLE.indices(4).count(), 4);
    }

    #[test]
    fn parses_and_rejects() {
        assert_eq!("2/5".parse::<Shard>(), Ok(Shard { index: 2, count: 5 }));
        assert_eq!("2/5".parse::<Shard>().map(|s| s.to_string()), Ok("2/5".into()));
        for bad in ["5/5", "1/0", "1", "a/3", "-1/3", "1/3/4"] {
            let err = bad.parse::<Shard>().expect_err(bad);
            assert!(err.contains(bad), "{bad}: {err}");
        }
    }
}
