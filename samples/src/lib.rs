//! The samples the processes of a run exchange, one type per service: the fixed-size types
//! ([`Tick`], [`Measurement`], ...), their topics ([`topic`]), their field lists ([`Record`]),
//! any of them as one value ([`any`]) and the buffer a step's inputs wait in ([`step_buffer`]).
//! No transport: with the `zero-copy` feature the types derive iceoryx2's `ZeroCopySend`,
//! which the bus needs; without it this crate depends on nothing.
//!
//! Every type is `#[repr(C)]`, `Copy`, made only of `u64`, `f64` and byte arrays (no padding, so
//! the bytes of a sample are fully determined by its values and repeat run after run), and
//! (feature `zero-copy`) derives `ZeroCopySend` so iceoryx2 can hand it across processes
//! without copying. Each sample
//! starts with a [`Header`] that names the lockstep step it belongs to and the instance that sent
//! it. Wall-clock measurements never go into these samples: they live on [`StepTiming`] and
//! [`PlannerTiming`], channels of their own, so that all other samples are bit-identical
//! between runs.
//!
//! [`Record`] describes a sample's fields by name so that loggers (MCAP schemas) and viewers can
//! treat every type generically.

pub mod any;
pub mod instance;
pub mod step_buffer;
pub mod topic;

pub use any::AnySample;
pub use instance::InstanceId;
pub use topic::{Sample, Topic};

#[cfg(feature = "zero-copy")]
use iceoryx2_bb_derive_macros::ZeroCopySend;
#[cfg(feature = "zero-copy")]
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// Common prefix of every sample.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "zero-copy", derive(ZeroCopySend))]
pub struct Header {
    /// Lockstep step `k` this sample belongs to.
    pub step: u64,
    /// Simulated time of step `k` \[s\] (`k * control_period`).
    pub sim_time: f64,
    /// The sending process (unique per process start within a run).
    pub sender: InstanceId,
}

/// Plant -> controllers, planner, supervisor: step `k` begins. The plant publishes it before it
/// integrates: it says what the plant applies over `[t_{k-1}, t_k]`, on whose decision, and
/// which controller must answer step `k` (from the step's [`Go`]).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "zero-copy", derive(ZeroCopySend))]
pub struct Tick {
    /// Step and sender (the plant).
    pub header: Header,
    /// Applied virtual torques `[tau_x, tau_y, tau_z]` for the interval ending at this step \[N m\].
    pub tau_v: [f64; 3],
    /// Instance id of the controller whose command this is (1: the supervisor's fallback or
    /// held command, and the zero torque of step 0).
    pub source: InstanceId,
    /// Instance id of the controller that must answer this step.
    pub active_controller: InstanceId,
}

/// Supervisor -> plant: step `k` may run. Either the supervisor has decided what the plant
/// applies over `[t_{k-1}, t_k]` (`decided = 1`: a fallback or held command, the first step,
/// a restarted plant's step), or it leaves the decision to the plant (`decided = 0`): the
/// plant takes the command of step `k - 1` of the controller active at `k - 1` if it passes
/// the gate's check, and otherwise waits for a decided `Go` of step `k`. A decided `Go`
/// voids the undecided ones of later steps.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "zero-copy", derive(ZeroCopySend))]
pub struct Go {
    /// Step and sender (the supervisor).
    pub header: Header,
    /// Instance id of the controller that must answer step `k`.
    pub active_controller: InstanceId,
    /// Its process id: the plant takes commands from this process (an attached controller
    /// is not a child of the supervisor, so the plant learns it here).
    pub active_pid: u64,
    /// 1 if `tau_v` and `source` are the supervisor's decision, 0 if the plant decides.
    pub decided: u64,
    /// The decided virtual torques \[N m\] (when `decided = 1`).
    pub tau_v: [f64; 3],
    /// Who produced them (when `decided = 1`), as [`Tick::source`].
    pub source: InstanceId,
}

/// Plant -> estimator: the sensor reading at step `k`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "zero-copy", derive(ZeroCopySend))]
pub struct Measurement {
    /// Step and sender (the plant).
    pub header: Header,
    /// Measured `[x, y, phi_x, phi_y, phi_z]` \[m, rad\] (with noise and quantisation if set).
    pub y: [f64; 5],
    /// Virtual torques the plant applied over the last interval \[N m\].
    pub applied_tau_v: [f64; 3],
}

/// Plant -> supervisor (log, viewer, metrics): the true state at step `k`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "zero-copy", derive(ZeroCopySend))]
pub struct PlantTruth {
    /// Step and sender (the plant).
    pub header: Header,
    /// True `q = [x, y, phi_x, phi_y, phi_z]`.
    pub q: [f64; 5],
    /// True `q'`.
    pub dq: [f64; 5],
    /// Wheel torques applied over the last interval \[N m\].
    pub tau: [f64; 3],
    /// External push force on the body during the last interval (world axes) \[N\].
    pub push: [f64; 3],
    /// Total mechanical energy \[J\].
    pub energy: f64,
    /// True total disturbance of the planes `[f_x, f_phi_y, f_y, f_phi_x]`, the quantity the
    /// ESO estimates: the plane's acceleration minus `g u` (paper Eq. 22-23).
    pub disturbance: [f64; 4],
}

/// Estimator -> controller: the estimated state at step `k`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "zero-copy", derive(ZeroCopySend))]
pub struct Estimate {
    /// Step and sender (the estimator).
    pub header: Header,
    /// Estimated `q`.
    pub q: [f64; 5],
    /// Estimated `q'`.
    pub dq: [f64; 5],
    /// Estimated total disturbances `[f_x, f_phi_y, f_y, f_phi_x]` (ESO third states).
    pub disturbance: [f64; 4],
}

/// Planner -> controller: the reference at step `k`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "zero-copy", derive(ZeroCopySend))]
pub struct Reference {
    /// Step and sender (the planner).
    pub header: Header,
    /// Reference `q_r`.
    pub q: [f64; 5],
    /// Reference `q_r'`.
    pub dq: [f64; 5],
    /// Reference `q_r''`.
    pub ddq: [f64; 5],
    /// Feedforward virtual torques `[tau_x, tau_y, tau_z]` (Eq. 92) \[N m\].
    pub tau_ff: [f64; 3],
    /// How many of the [`OBSTACLE_ROWS`] half-planes below are set (the nearest obstacles of
    /// the reference's flat output, nearest first; 0 without obstacles).
    pub obstacle_count: u64,
    /// Outward unit normals `n` of the half-planes `n . p_F <= d` the flat output `p_F` must
    /// keep, `[n_x, n_y]` per row.
    pub obstacle_normal: [f64; 2 * OBSTACLE_ROWS],
    /// Offsets `d` of the half-planes \[m\] (the obstacle's supporting line moved out by the
    /// footprint radius).
    pub obstacle_offset: [f64; OBSTACLE_ROWS],
    /// Rates `d'` of the offsets \[m/s\] (0 for a static obstacle).
    pub obstacle_speed: [f64; OBSTACLE_ROWS],
    /// Per row, a mover's disc `[c_x, c_y, radius, v_x, v_y]` (centre \[m\], radius with the
    /// footprint added \[m\], velocity \[m/s\]), from which the safety filter takes the
    /// separating half-plane at the estimate's flat output; radius 0 for a static obstacle.
    pub obstacle_disc: [f64; DISC_VALUES * OBSTACLE_ROWS],
}

/// How many values [`Reference::obstacle_disc`] holds per row.
pub const DISC_VALUES: usize = 5;

/// How many obstacle half-planes a [`Reference`] carries at most.
pub const OBSTACLE_ROWS: usize = 4;

/// Bits of [`Command::flags`].
pub mod command_flags {
    /// The safety filter's QP was solved and changed the nominal command.
    pub const QP_ACTIVE: u64 = 1;
    /// The QP was infeasible or the solver failed; the documented fallback was used.
    pub const QP_FALLBACK: u64 = 1 << 1;
    /// At least one wheel torque was clipped to the torque limit.
    pub const SATURATED: u64 = 1 << 2;
    /// The run's `[safety]` filter changed the controller's command (its QP was solved).
    /// Reserved: set only by the filter, never from a controller's own flags.
    pub const SAFETY_FILTERED: u64 = 1 << 62;
    /// The run's `[safety]` filter could not keep every obstacle half-plane and relaxed them
    /// (`filter = "tilt+obstacles"`). Reserved like [`SAFETY_FILTERED`].
    pub const OBSTACLE_RELAXED: u64 = 1 << 61;
    /// The sender is not the active controller of the step and computed nothing (the
    /// supervisor ignores the command). Reserved: a controller's own flags never carry it.
    pub const IDLE: u64 = 1 << 63;
}

/// Controller -> supervisor: the command for step `k`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "zero-copy", derive(ZeroCopySend))]
pub struct Command {
    /// Step and sender (the controller instance).
    pub header: Header,
    /// Commanded virtual torques `[tau_x, tau_y, tau_z]` \[N m\].
    pub tau_v: [f64; 3],
    /// The corresponding wheel torques `Omega tau_v` \[N m\].
    pub tau: [f64; 3],
    /// The nominal virtual torques before the safety filter \[N m\].
    pub nominal_tau_v: [f64; 3],
    /// Barrier value `h = theta_max^2 - phi_x^2 - phi_y^2` at the estimate.
    pub barrier: f64,
    /// [`command_flags`] bits.
    pub flags: u64,
    /// The run's `[safety]` filter's rows that bound the command: bit `k` tilt row `k`, bit
    /// `32 + i` obstacle row `i` (0 without the filter or when it did not solve).
    pub active_rows: u64,
    /// The obstacle rows' multipliers (`filter = "tilt+obstacles"`).
    pub obstacle_multiplier: [f64; OBSTACLE_ROWS],
    /// `h = d - n . p_F` of each obstacle row at the estimate \[m\]: the first is the nearest
    /// obstacle's (0 for an unused row).
    pub obstacle_margin: [f64; OBSTACLE_ROWS],
}

/// Kinds of [`Event`].
#[repr(u64)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventKind {
    /// A stage missed its deadline.
    DeadlineMiss = 1,
    /// A command was refused (non-finite, over the limit, or from an inactive instance).
    CommandRefused = 2,
    /// The supervisor's fallback controller produced the step's command.
    Fallback = 3,
    /// The active controller changed.
    Swap = 4,
    /// A component process died or hung.
    ComponentFault = 5,
    /// A component process was (re)started.
    ComponentStart = 6,
    /// The log writer's queue was full (a sample could not be queued in time).
    LogBackpressure = 7,
    /// Informational text.
    Info = 8,
    /// Samples of a publisher that may not publish on their topic were refused (the first of
    /// each such publisher; see `bus::trust`).
    Foreign = 9,
    /// The run's safety filter relaxed the obstacle barrier (the first step of each stretch of
    /// commands flagged `OBSTACLE_RELAXED`).
    ObstacleRelaxed = 10,
}

impl EventKind {
    /// Whether events of kind `kind` depend on the wall clock rather than on the simulation: a
    /// process announcing itself (it arrives at whatever step the lockstep has reached), the log
    /// writer's back-pressure, and informational answers to requests made in wall time. They
    /// are logged on the channel [`crate::topic::WALL_EVENT_CHANNEL`], so that `/event` holds
    /// only what repeats bit for bit from run to run.
    pub fn is_wall_clock(kind: u64) -> bool {
        [EventKind::ComponentStart, EventKind::LogBackpressure, EventKind::Info]
            .iter()
            .any(|k| *k as u64 == kind)
    }
}

/// Supervisor: something happened at step `k` (also written to the log).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "zero-copy", derive(ZeroCopySend))]
pub struct Event {
    /// Step and sender.
    pub header: Header,
    /// [`EventKind`] as its number.
    pub kind: u64,
    /// Instance id the event is about (0 if none).
    pub subject: InstanceId,
    /// UTF-8 text, NUL padded.
    pub text: [u8; TEXT_LEN],
}

impl Default for Event {
    fn default() -> Self {
        Self { header: Header::default(), kind: 0, subject: InstanceId::NONE, text: [0; TEXT_LEN] }
    }
}

impl Event {
    /// An event with its text truncated (at a char boundary) to fit.
    pub fn new(header: Header, kind: EventKind, subject: InstanceId, text: &str) -> Self {
        Self { header, kind: kind as u64, subject, text: encode_text(text) }
    }

    /// The event's text.
    pub fn text(&self) -> &str {
        decode_text(&self.text)
    }
}

/// Capacity of the fixed text fields of [`Event`], [`JoinRequest`] and [`Admission`] \[bytes\].
pub const TEXT_LEN: usize = 112;

/// `text` as NUL-padded UTF-8, truncated at a char boundary to fit `N` bytes.
fn encode_text<const N: usize>(text: &str) -> [u8; N] {
    let mut buf = [0u8; N];
    let mut end = text.len().min(buf.len());
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    buf[..end].copy_from_slice(&text.as_bytes()[..end]);
    buf
}

/// The text of a NUL-padded UTF-8 field.
fn decode_text<const N: usize>(buf: &[u8; N]) -> &str {
    let end = buf.iter().position(|&b| b == 0).unwrap_or(buf.len());
    std::str::from_utf8(&buf[..end]).unwrap_or("<invalid utf-8>")
}

/// Supervisor -> every node of the run: leave the node loop cleanly.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "zero-copy", derive(ZeroCopySend))]
pub struct Stop {
    /// Step and sender (the supervisor); the last step of the run.
    pub header: Header,
    /// Instance id of the node that must stop, or [`Stop::ALL`] for every node.
    pub target: InstanceId,
}

impl Stop {
    /// [`Stop::target`] value addressing every node of the run ([`InstanceId::NONE`]).
    pub const ALL: InstanceId = InstanceId::NONE;

    /// Whether this stop request addresses the node with instance id `instance`.
    pub fn applies_to(&self, instance: InstanceId) -> bool {
        self.target == Self::ALL || self.target == instance
    }
}

/// Kinds of [`ControlRequest`].
#[repr(u64)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControlKind {
    /// Replace the active controller by a new process of the built-in law named in the text.
    Swap = 1,
    /// Replace the active controller by a new process started from the command in the text
    /// (JSON: `{"argv": [...], "cwd": "..."}`).
    SwapExec = 2,
    /// Make the standby controller whose instance id is the text the active one.
    SwapTo = 3,
    /// List the run's processes: one `Info` event per process, then one whose text is `end`.
    List = 4,
    /// Replace the active controller by a new process stepping the controller FMU of the
    /// text (JSON: `{"path": "...", "map": {...}, "parameters": {...}}`).
    SwapFmu = 5,
}

impl ControlKind {
    /// The kind whose number is `n`.
    pub fn from_u64(n: u64) -> Option<Self> {
        [Self::Swap, Self::SwapExec, Self::SwapTo, Self::List, Self::SwapFmu]
            .into_iter()
            .find(|k| *k as u64 == n)
    }
}

/// Capacity of [`ControlRequest::text`] \[bytes\]: a command line with its working directory.
pub const REQUEST_TEXT_LEN: usize = 1024;

/// Any process (e.g. `ballbot swap`) -> supervisor: a request about the live run. The supervisor
/// answers with [`Event`]s of kind [`EventKind::Info`] whose `subject` is the requester.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "zero-copy", derive(ZeroCopySend))]
pub struct ControlRequest {
    /// Step (0 when unknown to the requester) and sender.
    pub header: Header,
    /// [`ControlKind`] as its number.
    pub kind: u64,
    /// UTF-8 argument (see [`ControlKind`]), NUL padded.
    pub text: [u8; REQUEST_TEXT_LEN],
}

impl Default for ControlRequest {
    fn default() -> Self {
        Self { header: Header::default(), kind: 0, text: [0; REQUEST_TEXT_LEN] }
    }
}

impl ControlRequest {
    /// A request; `None` if `text` does not fit [`REQUEST_TEXT_LEN`] bytes.
    pub fn new(header: Header, kind: ControlKind, text: &str) -> Option<Self> {
        (text.len() <= REQUEST_TEXT_LEN).then(|| Self {
            header,
            kind: kind as u64,
            text: encode_text(text),
        })
    }

    /// The request's argument text.
    pub fn text(&self) -> &str {
        decode_text(&self.text)
    }
}

/// Version of the controller protocol: the meaning of [`Estimate`], [`Reference`], [`Tick`],
/// [`Command`], [`JoinRequest`] and [`Admission`] as a controller sees them. A controller
/// announces the version it speaks when it joins; the supervisor admits only its own.
pub const PROTOCOL_VERSION: u64 = 2;

/// Controller -> supervisor: a controller process asks to join the run (the first thing it
/// does). Answered by an [`Admission`] addressed to `header.sender`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "zero-copy", derive(ZeroCopySend))]
pub struct JoinRequest {
    /// Step (0: unknown to the joiner) and sender (the instance id the process will use).
    pub header: Header,
    /// The [`PROTOCOL_VERSION`] the controller was written for.
    pub protocol_version: u64,
    /// The joiner's process id.
    pub pid: u64,
    /// What it is, for `ballbot ps` (a law name or a command line), UTF-8, NUL padded.
    pub text: [u8; TEXT_LEN],
}

impl Default for JoinRequest {
    fn default() -> Self {
        Self { header: Header::default(), protocol_version: 0, pid: 0, text: [0; TEXT_LEN] }
    }
}

impl JoinRequest {
    /// A request with its text truncated (at a char boundary) to fit.
    pub fn new(header: Header, protocol_version: u64, pid: u64, text: &str) -> Self {
        Self { header, protocol_version, pid, text: encode_text(text) }
    }

    /// What the joiner says it is.
    pub fn text(&self) -> &str {
        decode_text(&self.text)
    }
}

/// Supervisor -> controller: the answer to a [`JoinRequest`], with what every step of the run
/// shares (the control period and the limits a command is checked against).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "zero-copy", derive(ZeroCopySend))]
pub struct Admission {
    /// Step and sender (the supervisor).
    pub header: Header,
    /// The instance id this answer is for.
    pub instance: InstanceId,
    /// 1: admitted; 0: refused (the text says why).
    pub admitted: u64,
    /// The supervisor's [`PROTOCOL_VERSION`].
    pub protocol_version: u64,
    /// Control period: one lockstep step \[s\].
    pub control_period: f64,
    /// Tilt bound `theta_max` of the cone `phi_x^2 + phi_y^2 <= theta_max^2` (Eq. 58) \[rad\].
    pub theta_max: f64,
    /// Wheel torque limit `|tau_i| <= tau_max` that the supervisor's gate enforces \[N m\].
    pub tau_max: f64,
    /// `Omega` (Eq. 13), row-major: wheel torques `tau = Omega tau_v`.
    pub omega: [f64; 9],
    /// Wall-time budget from a step's tick to its command \[s\].
    pub step_deadline: f64,
    /// 1: the instance replaces another controller, so its first active step starts from that
    /// step's estimate, reference and applied torque; 0: it is the run's first controller.
    pub takes_over: u64,
    /// The run's robot (Table 1), in `model::Params::to_array` order.
    pub params: [f64; 13],
    /// The run's `[safety] filter`: 0 off, 1 the tilt barrier, 2 the tilt and the obstacle
    /// barriers on every command of this controller (applied by the `protocol` crate after the
    /// controller's step; the obstacles come with each [`Reference`]).
    pub safety_filter: u64,
    /// `[safety] obstacle_rate` \[1/s\] (with `safety_filter = 2`).
    pub safety_obstacle_rate: f64,
    /// `[controller.ecbf] form`: 0 the polygon, 1 the paper's cone.
    pub ecbf_form: u64,
    /// `[controller.ecbf] sides`.
    pub ecbf_sides: u64,
    /// `[controller.ecbf] k` (`K_l`, Eq. 60).
    pub ecbf_k: [f64; 2],
    /// `[controller.ecbf] relaxation_weight`, 0 for the hard QP.
    pub ecbf_relaxation_weight: f64,
    /// `[controller.ecbf] robust_margin` (1: on).
    pub ecbf_robust_margin: u64,
    /// `[controller.ecbf] fdot_max` \[rad/s^3\].
    pub ecbf_fdot_max: f64,
    /// `[controller.ecbf] observer_gamma`.
    pub ecbf_observer_gamma: [f64; 3],
    /// `[controller.ecbf] observer_eps` \[s\].
    pub ecbf_observer_eps: f64,
    /// Why it was refused (empty when admitted), UTF-8, NUL padded.
    pub text: [u8; TEXT_LEN],
}

impl Default for Admission {
    fn default() -> Self {
        Self {
            header: Header::default(),
            instance: InstanceId::NONE,
            admitted: 0,
            protocol_version: 0,
            control_period: 0.0,
            theta_max: 0.0,
            tau_max: 0.0,
            omega: [0.0; 9],
            step_deadline: 0.0,
            takes_over: 0,
            params: [0.0; 13],
            safety_filter: 0,
            safety_obstacle_rate: 0.0,
            ecbf_form: 0,
            ecbf_sides: 0,
            ecbf_k: [0.0; 2],
            ecbf_relaxation_weight: 0.0,
            ecbf_robust_margin: 0,
            ecbf_fdot_max: 0.0,
            ecbf_observer_gamma: [0.0; 3],
            ecbf_observer_eps: 0.0,
            text: [0; TEXT_LEN],
        }
    }
}

impl Admission {
    /// The reason of a refusal.
    pub fn text(&self) -> &str {
        decode_text(&self.text)
    }

    /// Sets the reason of a refusal, truncated (at a char boundary) to fit.
    pub fn with_text(self, text: &str) -> Self {
        Self { text: encode_text(text), ..self }
    }
}

/// Supervisor: wall-clock timings of one step (nanoseconds). Not deterministic by nature, so kept
/// apart from every other sample.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "zero-copy", derive(ZeroCopySend))]
pub struct StepTiming {
    /// Step and sender (the supervisor).
    pub header: Header,
    /// Wall time from the tick to the measurement, estimate, reference and command \[ns\].
    pub stage_ns: [u64; 4],
    /// Wall time of the whole step \[ns\].
    pub step_ns: u64,
}

/// Planner: the wall-clock cost of one online replanning cycle (`[planner] replan = true`).
/// Not deterministic by nature, so kept apart from every other sample, like [`StepTiming`].
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "zero-copy", derive(ZeroCopySend))]
pub struct PlannerTiming {
    /// The cycle's first step and sender (the planner).
    pub header: Header,
    /// The cycle's index (cycle `c` starts at step `c` times the control steps per cycle).
    pub cycle: u64,
    /// Wall time of the cycle's solve: its linearisation and its convex program \[ns\].
    pub solve_ns: u64,
}

/// One field value of a sample, as seen by [`Record::visit`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value<'a> {
    /// An unsigned integer.
    U64(u64),
    /// A float.
    F64(f64),
    /// A fixed-length float array.
    F64s(&'a [f64]),
    /// A fixed-length integer array.
    U64s(&'a [u64]),
    /// Text.
    Text(&'a str),
}

/// A sample type that can describe its fields by name (in declaration order, header flattened
/// as `step`, `sim_time`, `sender`). Loggers derive their schema from a default sample.
pub trait Record: Copy + Default + 'static {
    /// Type name used for schemas, e.g. `ballbot.Measurement`.
    const TYPE_NAME: &'static str;
    /// The header of this sample.
    fn header(&self) -> &Header;
    /// Calls `f` with each field's name and value. Generic over `f` (a `dyn FnMut` too), so
    /// that a visitor that is a closure is built into every field's call: the MCAP writer
    /// encodes every logged sample this way.
    fn visit<F: FnMut(&'static str, Value<'_>) + ?Sized>(&self, f: &mut F);
}

fn visit_header<F: FnMut(&'static str, Value<'_>) + ?Sized>(h: &Header, f: &mut F) {
    f("step", Value::U64(h.step));
    f("sim_time", Value::F64(h.sim_time));
    f("sender", Value::U64(h.sender.0));
}

macro_rules! record {
    ($ty:ident, $name:literal, { $($field:ident : $kind:ident),* $(,)? }) => {
        impl Record for $ty {
            const TYPE_NAME: &'static str = $name;
            fn header(&self) -> &Header {
                &self.header
            }
            fn visit<F: FnMut(&'static str, Value<'_>) + ?Sized>(&self, f: &mut F) {
                visit_header(&self.header, f);
                $( f(stringify!($field), record!(@value $kind, self.$field)); )*
            }
        }
    };
    (@value U64, $e:expr) => { Value::U64($e) };
    (@value Id, $e:expr) => { Value::U64($e.0) };
    (@value F64, $e:expr) => { Value::F64($e) };
    (@value F64s, $e:expr) => { Value::F64s(&$e) };
    (@value U64s, $e:expr) => { Value::U64s(&$e) };
}

record!(Tick, "ballbot.Tick", { tau_v: F64s, source: Id, active_controller: Id });
record!(Go, "ballbot.Go", {
    active_controller: Id, active_pid: U64, decided: U64, tau_v: F64s, source: Id
});
record!(Measurement, "ballbot.Measurement", { y: F64s, applied_tau_v: F64s });
record!(PlantTruth, "ballbot.PlantTruth", {
    q: F64s, dq: F64s, tau: F64s, push: F64s, energy: F64, disturbance: F64s
});
record!(Estimate, "ballbot.Estimate", { q: F64s, dq: F64s, disturbance: F64s });
record!(Reference, "ballbot.Reference", {
    q: F64s, dq: F64s, ddq: F64s, tau_ff: F64s, obstacle_count: U64, obstacle_normal: F64s,
    obstacle_offset: F64s, obstacle_speed: F64s, obstacle_disc: F64s
});
record!(Command, "ballbot.Command", {
    tau_v: F64s, tau: F64s, nominal_tau_v: F64s, barrier: F64, flags: U64, active_rows: U64,
    obstacle_multiplier: F64s, obstacle_margin: F64s
});
record!(StepTiming, "ballbot.StepTiming", { stage_ns: U64s, step_ns: U64 });
record!(PlannerTiming, "ballbot.PlannerTiming", { cycle: U64, solve_ns: U64 });
record!(Stop, "ballbot.Stop", { target: Id });

impl Record for Event {
    const TYPE_NAME: &'static str = "ballbot.Event";
    fn header(&self) -> &Header {
        &self.header
    }
    fn visit<F: FnMut(&'static str, Value<'_>) + ?Sized>(&self, f: &mut F) {
        visit_header(&self.header, f);
        f("kind", Value::U64(self.kind));
        f("subject", Value::U64(self.subject.0));
        f("text", Value::Text(self.text()));
    }
}

impl Record for JoinRequest {
    const TYPE_NAME: &'static str = "ballbot.JoinRequest";
    fn header(&self) -> &Header {
        &self.header
    }
    fn visit<F: FnMut(&'static str, Value<'_>) + ?Sized>(&self, f: &mut F) {
        visit_header(&self.header, f);
        f("protocol_version", Value::U64(self.protocol_version));
        f("pid", Value::U64(self.pid));
        f("text", Value::Text(self.text()));
    }
}

impl Record for Admission {
    const TYPE_NAME: &'static str = "ballbot.Admission";
    fn header(&self) -> &Header {
        &self.header
    }
    fn visit<F: FnMut(&'static str, Value<'_>) + ?Sized>(&self, f: &mut F) {
        visit_header(&self.header, f);
        f("instance", Value::U64(self.instance.0));
        f("admitted", Value::U64(self.admitted));
        f("protocol_version", Value::U64(self.protocol_version));
        f("control_period", Value::F64(self.control_period));
        f("theta_max", Value::F64(self.theta_max));
        f("tau_max", Value::F64(self.tau_max));
        f("omega", Value::F64s(&self.omega));
        f("step_deadline", Value::F64(self.step_deadline));
        f("takes_over", Value::U64(self.takes_over));
        f("params", Value::F64s(&self.params));
        f("safety_filter", Value::U64(self.safety_filter));
        f("safety_obstacle_rate", Value::F64(self.safety_obstacle_rate));
        f("ecbf_form", Value::U64(self.ecbf_form));
        f("ecbf_sides", Value::U64(self.ecbf_sides));
        f("ecbf_k", Value::F64s(&self.ecbf_k));
        f("ecbf_relaxation_weight", Value::F64(self.ecbf_relaxation_weight));
        f("ecbf_robust_margin", Value::U64(self.ecbf_robust_margin));
        f("ecbf_fdot_max", Value::F64(self.ecbf_fdot_max));
        f("ecbf_observer_gamma", Value::F64s(&self.ecbf_observer_gamma));
        f("ecbf_observer_eps", Value::F64(self.ecbf_observer_eps));
        f("text", Value::Text(self.text()));
    }
}

impl Record for ControlRequest {
    const TYPE_NAME: &'static str = "ballbot.ControlRequest";
    fn header(&self) -> &Header {
        &self.header
    }
    fn visit<F: FnMut(&'static str, Value<'_>) + ?Sized>(&self, f: &mut F) {
        visit_header(&self.header, f);
        f("kind", Value::U64(self.kind));
        f("text", Value::Text(self.text()));
    }
}

/// The text of the event that reports a failed step of a component (the node's report, and
/// what the in-process runner logs for the same failure).
pub fn failure_text(
    role: &str,
    instance: InstanceId,
    step: u64,
    error: &dyn std::fmt::Display,
) -> String {
    format!("{role} {instance} failed at step {step}: {error}")
}
