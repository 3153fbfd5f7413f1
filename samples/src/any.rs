//! [`AnySample`]: a sample of any topic, for code that handles every topic alike (loggers,
//! viewers, the lockstep runners' sinks).

use crate::topic::Topic;
use crate::{
    Admission, Command, ControlRequest, Estimate, Event, Go, Header, JoinRequest, Measurement,
    PlannerTiming, PlantTruth, Record, Reference, StepTiming, Stop, Tick, Value,
};

macro_rules! any_sample {
    ($($variant:ident($ty:ty) in $store:ty),* $(,)?) => {
        /// A sample of any topic. The rare samples larger than the per-step ones (a control
        /// request carries a kilobyte of text, an admission the controller's whole set-up) are
        /// boxed, so that a sample is no larger than the largest per-step one (the lockstep
        /// copies every sample it logs into the logger's queue).
        #[derive(Clone, Debug, PartialEq)]
        // The per-step samples stay unboxed (above): the reference, with its obstacle rows and
        // movers' discs, is the largest of them by design.
        #[allow(clippy::large_enum_variant)]
        pub enum AnySample {
            $(#[doc = concat!("A [`", stringify!($ty), "`].")] $variant($store),)*
        }

        impl AnySample {
            /// The topic this sample belongs to.
            pub fn topic(&self) -> Topic {
                match self { $(AnySample::$variant(_) => Topic::$variant,)* }
            }

            /// Whether the sample depends on the wall clock (an event of a wall-clock kind,
            /// [`crate::EventKind::is_wall_clock`]): it is logged apart, on
            /// [`crate::topic::WALL_EVENT_CHANNEL`].
            pub fn is_wall_clock(&self) -> bool {
                matches!(self, AnySample::Event(e) if crate::EventKind::is_wall_clock(e.kind))
            }

            /// The log channel this sample is written to: its topic's, except that an event
            /// that depends on the wall clock goes to [`crate::topic::WALL_EVENT_CHANNEL`].
            pub fn log_channel(&self) -> &'static str {
                if self.is_wall_clock() {
                    crate::topic::WALL_EVENT_CHANNEL
                } else {
                    self.topic().log_channel()
                }
            }

            /// The sample's header.
            pub fn header(&self) -> &Header {
                match self { $(AnySample::$variant(s) => s.header(),)* }
            }

            /// Calls `f` with each field's name and value (see [`Record::visit`]).
            pub fn visit<F: FnMut(&'static str, Value<'_>) + ?Sized>(&self, f: &mut F) {
                match self { $(AnySample::$variant(s) => s.visit(f),)* }
            }

            /// A default sample of a topic's type (its field list defines the topic's schema).
            pub fn default_of(topic: Topic) -> Self {
                match topic { $(Topic::$variant => AnySample::$variant(<$ty>::default().into()),)* }
            }

            /// The schema name of the sample's type.
            pub fn type_name(&self) -> &'static str {
                match self { $(AnySample::$variant(_) => <$ty as Record>::TYPE_NAME,)* }
            }
        }

        $(impl From<$ty> for AnySample {
            fn from(sample: $ty) -> Self {
                AnySample::$variant(sample.into())
            }
        })*
    };
}

any_sample!(
    Tick(Tick) in Tick,
    Go(Go) in Go,
    Measurement(Measurement) in Measurement,
    Truth(PlantTruth) in PlantTruth,
    Estimate(Estimate) in Estimate,
    Reference(Reference) in Reference,
    Command(Command) in Command,
    Event(Event) in Event,
    Timing(StepTiming) in StepTiming,
    PlannerTiming(PlannerTiming) in PlannerTiming,
    Control(ControlRequest) in Box<ControlRequest>,
    Stop(Stop) in Stop,
    Join(JoinRequest) in JoinRequest,
    Admission(Admission) in Box<Admission>,
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sample_of_any_topic_is_no_larger_than_the_largest_per_step_sample() {
        let per_step = [
            size_of::<Tick>(),
            size_of::<Go>(),
            size_of::<Measurement>(),
            size_of::<PlantTruth>(),
            size_of::<Estimate>(),
            size_of::<Reference>(),
            size_of::<Command>(),
            size_of::<StepTiming>(),
        ];
        let largest = per_step.into_iter().max().unwrap();
        assert!(
            size_of::<AnySample>() <= largest + 8,
            "{} > {largest} + 8",
            size_of::<AnySample>()
        );
    }
}
