//! [`InstanceId`]: who a sample is from or about.

#[cfg(feature = "zero-copy")]
use iceoryx2_bb_derive_macros::ZeroCopySend;
#[cfg(feature = "zero-copy")]
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// The instance id of a process of a run: fixed ids for the supervisor and the chain's nodes,
/// one id per controller process the supervisor starts ([`InstanceId::controller`]), one per
/// command-line client ([`InstanceId::client`]) and one per controller that attaches itself
/// ([`InstanceId::attached`]), in ranges that do not overlap. On the wire it is the
/// `u64` it wraps (`#[repr(C)]` of one `u64`: the same layout).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[cfg_attr(feature = "zero-copy", derive(ZeroCopySend))]
pub struct InstanceId(pub u64);

impl InstanceId {
    /// No instance: an event about no process in particular; as a stop's target, every node
    /// ([`crate::Stop::ALL`]).
    pub const NONE: Self = Self(0);
    /// The supervisor, and the source of its fallback or held commands.
    pub const SUPERVISOR: Self = Self(1);
    /// The plant.
    pub const PLANT: Self = Self(2);
    /// The estimator.
    pub const ESTIMATOR: Self = Self(3);
    /// The planner.
    pub const PLANNER: Self = Self(4);
    /// The run's first controller ([`InstanceId::controller`]`(0)`).
    pub const FIRST_CONTROLLER: Self = Self(100);
    /// The first id of the command-line clients of a live run (`ballbot swap`, `ballbot ps`):
    /// `CLIENT_BASE + pid`, above every controller the supervisor can start.
    pub const CLIENT_BASE: Self = Self(1 << 32);
    /// The first id of the controllers that attach themselves: `ATTACH_BASE + pid`.
    pub const ATTACH_BASE: Self = Self(1 << 40);

    /// The `n`-th controller the supervisor starts in a run (0: the first).
    pub const fn controller(n: u64) -> Self {
        Self(Self::FIRST_CONTROLLER.0 + n)
    }

    /// The controller that attached itself from process `pid`.
    pub const fn attached(pid: u32) -> Self {
        Self(Self::ATTACH_BASE.0 + pid as u64)
    }

    /// The command-line client of process `pid`.
    pub const fn client(pid: u32) -> Self {
        Self(Self::CLIENT_BASE.0 + pid as u64)
    }

    /// Whether this is a controller's id (started by the supervisor or attached).
    pub const fn is_controller(self) -> bool {
        (self.0 >= Self::FIRST_CONTROLLER.0 && self.0 < Self::CLIENT_BASE.0) || self.is_attached()
    }

    /// Whether this is the id of a controller that attached itself.
    pub const fn is_attached(self) -> bool {
        self.0 >= Self::ATTACH_BASE.0
    }
}

impl std::fmt::Display for InstanceId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

impl std::str::FromStr for InstanceId {
    type Err = std::num::ParseIntError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        s.parse().map(Self)
    }
}

#[cfg(test)]
mod tests {
    use super::InstanceId;

    #[test]
    fn the_ranges_do_not_overlap() {
        let fixed = [InstanceId::SUPERVISOR, InstanceId::PLANT, InstanceId::ESTIMATOR];
        assert!(fixed.iter().chain([&InstanceId::PLANNER]).all(|i| !i.is_controller()));
        assert!(!InstanceId::NONE.is_controller());
        assert_eq!(InstanceId::controller(0), InstanceId::FIRST_CONTROLLER);
        assert!(InstanceId::controller(7).is_controller());
        assert!(!InstanceId::controller(7).is_attached());
        let attached = InstanceId::attached(u32::MAX);
        assert!(attached.is_controller() && attached.is_attached());
        assert!(
            !InstanceId::client(1).is_controller() && !InstanceId::client(u32::MAX).is_attached()
        );
        assert!(InstanceId::controller(1 << 31) < InstanceId::client(0));
        assert!(InstanceId::client(u32::MAX) < InstanceId::attached(0));
        assert_eq!("101".parse(), Ok(InstanceId::controller(1)));
        assert_eq!(InstanceId::PLANT.to_string(), "2");
    }
}
