//! [`AnySample`]: a sample of any topic, for code that handles every topic alike (loggers,
//! viewers, the lockstep runners' sinks).

use crate::topic::Topic;
use crate::{
    Admission, Command, ControlRequest, Estimate, Event, Go, Header, JoinRequest, Measurement,
    PlantTruth, Record, Reference, StepTiming, Stop, Tick, Value,
};

macro_rules! any_sample {
    ($($variant:ident($ty:ty)),* $(,)?) => {
        /// A sample of any topic.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub enum AnySample {
            $(#[doc = concat!("A [`", stringify!($ty), "`].")] $variant($ty),)*
        }

        impl AnySample {
            /// The topic this sample belongs to.
            pub fn topic(&self) -> Topic {
                match self { $(AnySample::$variant(_) => Topic::$variant,)* }
            }

            /// The log channel this sample is written to: its topic's, except that an event
            /// that depends on the wall clock goes to [`crate::topic::WALL_EVENT_CHANNEL`].
            pub fn log_channel(&self) -> &'static str {
                match self {
                    AnySample::Event(e) if crate::EventKind::is_wall_clock(e.kind) => {
                        crate::topic::WALL_EVENT_CHANNEL
                    }
                    other => other.topic().log_channel(),
                }
            }

            /// The sample's header.
            pub fn header(&self) -> &Header {
                match self { $(AnySample::$variant(s) => s.header(),)* }
            }

            /// Calls `f` with each field's name and value (see [`Record::visit`]).
            pub fn visit(&self, f: &mut dyn FnMut(&'static str, Value<'_>)) {
                match self { $(AnySample::$variant(s) => s.visit(f),)* }
            }

            /// A default sample of a topic's type (its field list defines the topic's schema).
            pub fn default_of(topic: Topic) -> Self {
                match topic { $(Topic::$variant => AnySample::$variant(<$ty>::default()),)* }
            }

            /// The schema name of the sample's type.
            pub fn type_name(&self) -> &'static str {
                match self { $(AnySample::$variant(_) => <$ty as Record>::TYPE_NAME,)* }
            }
        }

        $(impl From<$ty> for AnySample {
            fn from(sample: $ty) -> Self {
                AnySample::$variant(sample)
            }
        })*
    };
}

any_sample!(
    Tick(Tick),
    Go(Go),
    Measurement(Measurement),
    Truth(PlantTruth),
    Estimate(Estimate),
    Reference(Reference),
    Command(Command),
    Event(Event),
    Timing(StepTiming),
    Control(ControlRequest),
    Stop(Stop),
    Join(JoinRequest),
    Admission(Admission),
);
