//! The per-run id that namespaces every service and node name of one run, so that two runs on
//! one machine never see each other's samples.

use std::fmt;
use std::str::FromStr;
use std::time::{SystemTime, UNIX_EPOCH};

use serde::{Deserialize, Serialize};

use crate::error::BusError;

/// Root of every name this project creates in iceoryx2.
pub(crate) const NAME_ROOT: &str = "ballbot";

/// Longest accepted run id (keeps node names under iceoryx2's 128-byte limit).
pub const MAX_RUN_ID_LEN: usize = 64;

/// Id of one run: 1 to [`MAX_RUN_ID_LEN`] ASCII letters, digits, `-` or `_`.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct RunId(String);

impl RunId {
    /// Validates `id`.
    pub fn new(id: &str) -> Result<Self, BusError> {
        let reason = if id.is_empty() {
            Some("it is empty")
        } else if id.len() > MAX_RUN_ID_LEN {
            Some("it is longer than 64 bytes")
        } else if !id.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_') {
            Some("only ASCII letters, digits, '-' and '_' are allowed")
        } else {
            None
        };
        match reason {
            Some(reason) => Err(BusError::InvalidRunId { id: id.to_owned(), reason }),
            None => Ok(Self(id.to_owned())),
        }
    }

    /// A fresh id from this process's pid and the wall clock (`<pid>-<nanoseconds in hex>`),
    /// unique among the runs started on one machine.
    pub fn generate() -> Self {
        let nanos = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_nanos());
        Self(format!("{}-{:x}", std::process::id(), nanos))
    }

    /// The process that generated this id ([`RunId::generate`]: `<pid>-<hex digits>`), if it
    /// has that form.
    pub fn generated_by(&self) -> Option<u32> {
        let (pid, nanos) = self.0.split_once('-')?;
        let hex = !nanos.is_empty() && nanos.bytes().all(|b| b.is_ascii_hexdigit());
        hex.then(|| pid.parse().ok()).flatten()
    }

    /// The id as text.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// `ballbot/<run_id>/<leaf>`: the name of a service or node of this run.
    pub(crate) fn scoped(&self, leaf: &str) -> String {
        format!("{NAME_ROOT}/{}/{leaf}", self.0)
    }
}

/// The run prefix (`ballbot/<run_id>/`) of an iceoryx2 name created by this crate, if it is one.
pub(crate) fn run_prefix_of(name: &str) -> Option<&str> {
    let rest = name.strip_prefix(NAME_ROOT)?.strip_prefix('/')?;
    let id_len = rest.find('/')?;
    Some(&name[..NAME_ROOT.len() + 1 + id_len + 1])
}

impl fmt::Display for RunId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl FromStr for RunId {
    type Err = BusError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::new(s)
    }
}

impl TryFrom<String> for RunId {
    type Error = BusError;
    fn try_from(s: String) -> Result<Self, Self::Error> {
        Self::new(&s)
    }
}

impl From<RunId> for String {
    fn from(id: RunId) -> Self {
        id.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accepts_valid_and_rejects_each_kind_of_bad_id() {
        assert_eq!(RunId::new("run_01-a").unwrap().as_str(), "run_01-a");
        for bad in ["", "a/b", "a b", "é", "../x", &"x".repeat(65)] {
            assert!(matches!(RunId::new(bad), Err(BusError::InvalidRunId { .. })), "{bad:?}");
        }
        assert!(RunId::new(&"x".repeat(64)).is_ok());
    }

    #[test]
    fn generated_ids_are_valid_and_distinct() {
        let a = RunId::generate();
        std::thread::sleep(std::time::Duration::from_millis(1));
        let b = RunId::generate();
        assert_ne!(a, b);
        assert_eq!(RunId::new(a.as_str()).unwrap(), a);
        assert!(a.as_str().starts_with(&format!("{}-", std::process::id())));
        assert_eq!(a.generated_by(), Some(std::process::id()));
        for other in ["run", "rogue-42", "42-", "42-xyz", "-ab"] {
            assert_eq!(RunId::new(other).unwrap().generated_by(), None, "{other}");
        }
    }

    #[test]
    fn run_prefix_round_trips_through_scoped_names() {
        let id = RunId::new("r1").unwrap();
        assert_eq!(id.scoped("tick"), "ballbot/r1/tick");
        assert_eq!(run_prefix_of(&id.scoped("tick")), Some("ballbot/r1/"));
        assert_eq!(run_prefix_of("ballbot/r1"), None);
        assert_eq!(run_prefix_of("other/r1/tick"), None);
        assert_eq!(run_prefix_of("ballbotx/r1/tick"), None);
    }
}
