//! One service per sample type: the [`Topic`] names, and the [`Sample`] trait that ties each
//! sample type to its topic.

use std::fmt::Debug;

use crate::any::AnySample;

/// What a sample type needs to travel: iceoryx2's `ZeroCopySend` with the `zero-copy`
/// feature, nothing without it.
#[cfg(feature = "zero-copy")]
pub use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend as Transfer;

/// What a sample type needs to travel: iceoryx2's `ZeroCopySend` with the `zero-copy`
/// feature, nothing without it.
#[cfg(not(feature = "zero-copy"))]
pub trait Transfer {}

#[cfg(not(feature = "zero-copy"))]
impl<T> Transfer for T {}

use crate::{
    Admission, Command, ControlRequest, Estimate, Event, Go, Header, JoinRequest, Measurement,
    PlannerTiming, PlantTruth, Record, Reference, StepTiming, Stop, Tick,
};

/// The log channel of the events that depend on the wall clock
/// ([`crate::EventKind::is_wall_clock`]); the other events are on `/event`.
pub const WALL_EVENT_CHANNEL: &str = "/event/wall";

/// The services of a run; each carries one sample type (see [`Sample::TOPIC`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Topic {
    /// [`Tick`]: plant -> controllers, planner, supervisor.
    Tick,
    /// [`Go`]: supervisor -> plant.
    Go,
    /// [`Measurement`]: plant -> estimator.
    Measurement,
    /// [`PlantTruth`]: plant -> supervisor.
    Truth,
    /// [`Estimate`]: estimator -> controller.
    Estimate,
    /// [`Reference`]: planner -> controller.
    Reference,
    /// [`Command`]: controller -> plant, supervisor.
    Command,
    /// [`Event`]: any node -> supervisor (and the supervisor's own log).
    Event,
    /// [`StepTiming`]: supervisor's wall-clock timings.
    Timing,
    /// [`PlannerTiming`]: the planner's wall-clock cost of each replanning cycle.
    PlannerTiming,
    /// [`ControlRequest`]: any process -> supervisor (hot-swap requests).
    Control,
    /// [`Stop`]: supervisor -> nodes.
    Stop,
    /// [`JoinRequest`]: controller -> supervisor (the protocol handshake).
    Join,
    /// [`Admission`]: supervisor -> controller (the answer to a join).
    Admission,
}

impl Topic {
    /// Every topic, in a fixed order.
    pub const ALL: [Topic; 14] = [
        Topic::Tick,
        Topic::Go,
        Topic::Measurement,
        Topic::Truth,
        Topic::Estimate,
        Topic::Reference,
        Topic::Command,
        Topic::Event,
        Topic::Timing,
        Topic::PlannerTiming,
        Topic::Control,
        Topic::Stop,
        Topic::Join,
        Topic::Admission,
    ];

    /// The last segment of the topic's service name (`ballbot/<run_id>/<name>`).
    pub fn name(self) -> &'static str {
        match self {
            Topic::Tick => "tick",
            Topic::Go => "go",
            Topic::Measurement => "measurement",
            Topic::Truth => "truth",
            Topic::Estimate => "estimate",
            Topic::Reference => "reference",
            Topic::Command => "command",
            Topic::Event => "event",
            Topic::Timing => "timing",
            Topic::PlannerTiming => "planner_timing",
            Topic::Control => "control",
            Topic::Stop => "stop",
            Topic::Join => "join",
            Topic::Admission => "admission",
        }
    }

    /// The topic's channel name in run logs (MCAP), e.g. `/truth`. The channels whose content
    /// depends on the wall clock end in `/wall`: the timings (the supervisor's
    /// steps and the planner's replanning cycles), the go-aheads (whether a step's
    /// was decided ahead depends on how the processes raced), the controller handshake (a
    /// controller joins at whatever step the lockstep has reached, and says its pid), and the
    /// wall-clock events ([`WALL_EVENT_CHANNEL`]); every other channel repeats bit for bit.
    pub fn log_channel(self) -> &'static str {
        match self {
            Topic::Tick => "/tick",
            Topic::Go => "/go/wall",
            Topic::Measurement => "/measurement",
            Topic::Truth => "/truth",
            Topic::Estimate => "/estimate",
            Topic::Reference => "/reference",
            Topic::Command => "/command",
            Topic::Event => "/event",
            Topic::Timing => "/timing/wall",
            Topic::PlannerTiming => "/timing/planner/wall",
            Topic::Control => "/control",
            Topic::Stop => "/stop",
            Topic::Join => "/join/wall",
            Topic::Admission => "/admission/wall",
        }
    }

    /// The topic whose log channel is `name` ([`WALL_EVENT_CHANNEL`] is [`Topic::Event`]).
    pub fn from_log_channel(name: &str) -> Option<Topic> {
        if name == WALL_EVENT_CHANNEL {
            return Some(Topic::Event);
        }
        Topic::ALL.into_iter().find(|t| t.log_channel() == name)
    }

    /// The schema name of the topic's sample type, e.g. `ballbot.PlantTruth`.
    pub fn type_name(self) -> &'static str {
        AnySample::default_of(self).type_name()
    }
}

/// A sample type that travels on the bus: fixed-size, `#[repr(C)]`, zero-copy sendable, with a
/// [`Header`] and a topic of its own.
pub trait Sample: Record + Transfer + Debug {
    /// The service this type is published on.
    const TOPIC: Topic;
    /// The header, for stamping step, simulated time and sender.
    fn header_mut(&mut self) -> &mut Header;
    /// The sample wrapped as an [`AnySample`].
    fn to_any(&self) -> AnySample;
}

macro_rules! sample {
    ($($ty:ident => $topic:ident),* $(,)?) => {
        $(impl Sample for $ty {
            const TOPIC: Topic = Topic::$topic;
            fn header_mut(&mut self) -> &mut Header {
                &mut self.header
            }
            fn to_any(&self) -> AnySample {
                AnySample::from(*self)
            }
        })*
    };
}

sample!(
    Tick => Tick,
    Go => Go,
    Measurement => Measurement,
    PlantTruth => Truth,
    Estimate => Estimate,
    Reference => Reference,
    Command => Command,
    Event => Event,
    StepTiming => Timing,
    PlannerTiming => PlannerTiming,
    ControlRequest => Control,
    Stop => Stop,
    JoinRequest => Join,
    Admission => Admission,
);

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn topic_names_are_distinct() {
        let names: HashSet<_> = Topic::ALL.iter().map(|t| t.name()).collect();
        assert_eq!(names.len(), Topic::ALL.len());
    }
}
