//! [`VizSink`]: turns the stream of [`Message`]s into Rerun entities. The live run and the
//! replay both feed it, so they show the same thing.
//!
//! Entities (all stable, tests and users rely on them):
//! - `world/obstacles`, `world/rrt/tree`, `world/rrt/waypoints` (static), `world/path` and
//!   `world/reference_path` (line strips), `world/reference` (the current reference point);
//! - `world/movers` (each moving obstacle as an upright cylinder of its radius, every
//!   [`MOVER_PERIOD`] of simulated time);
//! - `world/ballbot` (translation to the ball centre), `world/ballbot/ball`,
//!   `world/ballbot/body` (rotation `R`, body box, `com` point, `wheels`),
//!   `world/ballbot/push` (push force arrow);
//! - `plots/<group>/<source>` scalar series (groups `position`, `tilt`, `yaw`, `velocity`,
//!   `torque`, `disturbance`, `safety`, `energy`, `deadline_misses`, `timing`: the step's
//!   `plots/timing/wall` and the replanning cycles' `plots/timing/planner`), shown in the
//!   tabs of [`crate::layout::TABS`]; `events` text log.
//!
//! Timelines: `step` (sequence) and `sim_time` (duration); the wall-clock `log_time` timeline
//! is disabled so that live and replayed recordings hold the same data.

use std::collections::{BTreeMap, HashSet};

use rerun::RecordingStream;
use rerun::components::FillMode;
use samples::{EventKind, command_flags};

use super::VizError;
use super::blueprint::Layout;
use super::layout::TABS;
use super::scene::{MOVER_PERIOD, Scene, body_rotation, quaternion_from_z, rotate, wheels};
use super::series;
use recording::{Message, Sample, Topic};

/// Root of the 3D scene.
pub const WORLD: &str = "world";

/// Longest wait for the stream to reach its viewer or file at the end of a run (a viewer that
/// was closed never acknowledges it).
pub const FLUSH_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(10);
/// Height of the cylinders that stand for the movers \[m\] (a person's).
pub const MOVER_HEIGHT: f64 = 1.7;
/// Root of the time series.
pub const PLOTS: &str = "plots";
/// The event log.
pub const EVENTS: &str = "events";

/// How often each kind of data is logged, in simulated time (0: every sample), and the tab the
/// viewer opens on. Thinning is a function of the samples only, so live and replay thin alike.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VizConfig {
    /// Period of the time series \[s\].
    pub plot_period: f64,
    /// Period of the robot's pose in 3D \[s\].
    pub scene_period: f64,
    /// Spacing in time of the points of the path line strips \[s\].
    pub path_period: f64,
    /// Length of the push arrow per newton \[m/N\].
    pub push_scale: f64,
    /// Index in [`crate::layout::TABS`] of the tab shown first.
    pub first_tab: usize,
}

impl Default for VizConfig {
    fn default() -> Self {
        Self {
            plot_period: 0.005,
            scene_period: 0.02,
            path_period: 0.1,
            push_scale: 0.02,
            first_tab: 0,
        }
    }
}

/// Admits a sample when at least `period` of simulated time has passed since the last one.
#[derive(Clone, Copy, Debug)]
struct Thinning {
    period: f64,
    next: f64,
}

impl Thinning {
    fn new(period: f64) -> Self {
        Self { period, next: f64::NEG_INFINITY }
    }

    fn admit(&mut self, t: f64) -> bool {
        // Tolerance: simulated times are k * dt, which may fall a rounding error short.
        if t + 1e-9 < self.next {
            return false;
        }
        self.next = t + self.period;
        true
    }
}

/// A line strip that grows by one point per `path_period`.
struct Path {
    entity: &'static str,
    color: rerun::Color,
    points: Vec<[f32; 3]>,
    /// The newest position, appended at [`VizSink::finish`] if not yet in `points`.
    last: Option<[f32; 3]>,
    thinning: Thinning,
}

/// Logs the run to a Rerun stream (see the module doc for the entities).
pub struct VizSink {
    rec: RecordingStream,
    scene: Scene,
    config: VizConfig,
    plots: BTreeMap<Topic, Thinning>,
    pose: Thinning,
    movers: Thinning,
    reference_point: Thinning,
    path: Path,
    reference_path: Path,
    declared: HashSet<String>,
    deadline_misses: u64,
}

/// The SDK's error as ours.
pub(crate) fn rerun(e: rerun::RecordingStreamError) -> VizError {
    VizError::Rerun(e.to_string())
}

fn f32s<const N: usize>(v: [f64; N]) -> [f32; N] {
    v.map(|x| x as f32)
}

impl VizSink {
    /// Validates the scene, sends the viewer layout (the scene tab first, the map framing the
    /// scene), logs the static part and returns the sink.
    pub fn new(rec: RecordingStream, scene: Scene, config: VizConfig) -> Result<Self, VizError> {
        scene.validate()?;
        for (name, v) in [
            ("plot_period", config.plot_period),
            ("scene_period", config.scene_period),
            ("path_period", config.path_period),
            ("push_scale", config.push_scale),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(VizError::BadScene(format!("viz config {name} = {v}")));
            }
        }
        if config.first_tab >= TABS.len() {
            return Err(VizError::BadScene(format!(
                "viz config first_tab = {} but there are {} tabs",
                config.first_tab,
                TABS.len()
            )));
        }
        rec.set_log_time_enabled(false);
        Layout {
            active_tab: config.first_tab,
            map: scene.map_frame(),
            duration_s: scene.duration_s,
        }
        .send(&rec)?;
        let path = |entity, color| Path {
            entity,
            color,
            points: Vec::new(),
            last: None,
            thinning: Thinning::new(config.path_period),
        };
        let sink = Self {
            plots: Topic::ALL.into_iter().map(|t| (t, Thinning::new(config.plot_period))).collect(),
            pose: Thinning::new(config.scene_period),
            movers: Thinning::new(MOVER_PERIOD),
            reference_point: Thinning::new(config.scene_period),
            path: path("world/path", rerun::Color::from_rgb(30, 110, 230)),
            reference_path: path("world/reference_path", rerun::Color::from_rgb(40, 160, 40)),
            declared: HashSet::new(),
            deadline_misses: 0,
            rec,
            scene,
            config,
        };
        sink.log_static()?;
        Ok(sink)
    }

    /// The robot's shapes and the planning problem, logged once.
    fn log_static(&self) -> Result<(), VizError> {
        let rec = &self.rec;
        let p = &self.scene.params;
        let grey = rerun::Color::from_rgb(150, 150, 160);
        rec.log_static(WORLD, &rerun::ViewCoordinates::RIGHT_HAND_Z_UP()).map_err(rerun)?;
        rec.log_static(
            "world/ballbot/ball",
            &rerun::Ellipsoids3D::from_radii([p.r_b as f32])
                .with_colors([rerun::Color::from_rgb(200, 60, 60)])
                .with_fill_mode(FillMode::Solid),
        )
        .map_err(rerun)?;
        // The body: a box from the top of the ball to twice the CoM height, CoM marked.
        let bottom = p.r_b;
        let top = 2.0 * p.l;
        rec.log_static(
            "world/ballbot/body",
            &rerun::Boxes3D::from_centers_and_half_sizes(
                [[0.0, 0.0, ((bottom + top) / 2.0) as f32]],
                [[p.r_b as f32, p.r_b as f32, ((top - bottom) / 2.0) as f32]],
            )
            .with_colors([grey]),
        )
        .map_err(rerun)?;
        rec.log_static(
            "world/ballbot/body/com",
            &rerun::Points3D::new([[0.0, 0.0, p.l as f32]]).with_radii([0.02]).with_labels(["CoM"]),
        )
        .map_err(rerun)?;
        let wheels = wheels(p);
        rec.log_static(
            "world/ballbot/body/wheels",
            &rerun::Cylinders3D::from_lengths_and_radii([0.3 * p.r_w as f32; 3], [p.r_w as f32; 3])
                .with_centers(wheels.map(|w| f32s(w.centre)))
                .with_quaternions(
                    wheels.map(|w| rerun::Quaternion::from_xyzw(f32s(quaternion_from_z(w.axle)))),
                )
                .with_colors([rerun::Color::from_rgb(40, 40, 40)])
                .with_fill_mode(FillMode::Solid),
        )
        .map_err(rerun)?;
        if !self.scene.obstacles.is_empty() {
            let strips = self.scene.obstacles.iter().map(|polygon| {
                let closed = polygon.iter().chain(polygon.first());
                rerun::LineStrip3D::from_iter(closed.map(|v| [v[0] as f32, v[1] as f32, 0.0]))
            });
            rec.log_static(
                "world/obstacles",
                &rerun::LineStrips3D::new(strips)
                    .with_colors([rerun::Color::from_rgb(230, 140, 20)])
                    .with_radii([0.01]),
            )
            .map_err(rerun)?;
        }
        if !self.scene.tree_edges.is_empty() {
            let edges = self.scene.tree_edges.iter().map(|[a, b]| {
                rerun::LineStrip3D::from_iter([a, b].map(|v| [v[0] as f32, v[1] as f32, 0.0]))
            });
            rec.log_static(
                "world/rrt/tree",
                &rerun::LineStrips3D::new(edges)
                    .with_colors([rerun::Color::from_rgb(120, 120, 200)])
                    .with_radii([0.002]),
            )
            .map_err(rerun)?;
        }
        if !self.scene.waypoints.is_empty() {
            let points = self.scene.waypoints.iter().map(|v| [v[0] as f32, v[1] as f32, 0.0]);
            rec.log_static(
                "world/rrt/waypoints",
                &rerun::Points3D::new(points)
                    .with_radii([0.03])
                    .with_colors([rerun::Color::from_rgb(40, 160, 40)]),
            )
            .map_err(rerun)?;
        }
        Ok(())
    }

    /// The movers at `t`: upright cylinders of [`MOVER_HEIGHT`] standing on the floor.
    fn log_movers(&self, t: f64) -> Result<(), VizError> {
        let movers = &self.scene.movers;
        let h = MOVER_HEIGHT as f32;
        let centres =
            movers.iter().filter_map(|m| m.at(t)).map(|c| [c[0] as f32, c[1] as f32, h / 2.0]);
        let cylinders = rerun::Cylinders3D::from_lengths_and_radii(
            vec![h; movers.len()],
            movers.iter().map(|m| m.radius as f32),
        )
        .with_centers(centres)
        .with_colors([rerun::Color::from_rgb(200, 40, 120)]);
        self.rec.log("world/movers", &cylinders).map_err(rerun)
    }

    /// Logs one live sample (the same as [`VizSink::consume`] of its [`Message`]).
    pub fn consume_sample(&mut self, sample: &Sample) -> Result<(), VizError> {
        self.consume(&Message::from_sample(sample).map_err(|e| VizError::Message(e.to_string()))?)
    }

    /// Logs one message. Messages of unknown topics are ignored.
    pub fn consume(&mut self, msg: &Message) -> Result<(), VizError> {
        let Some(topic) = msg.channel() else {
            return Ok(());
        };
        let step = msg.step()?;
        let t = msg.sim_time()?;
        if !(t.is_finite() && t >= 0.0) {
            return Err(VizError::Message(format!("{}: step {step} has sim_time {t}", msg.topic)));
        }
        let plot = self.plots.get_mut(&topic).is_some_and(|thinning| thinning.admit(t));
        self.rec.set_time_sequence("step", step as i64);
        self.rec.set_duration_secs("sim_time", t);
        match topic {
            Topic::Truth => self.truth(msg, t, plot),
            Topic::Reference => self.reference(msg, t, plot),
            Topic::Estimate if plot => self.estimate(msg),
            Topic::Measurement if plot => self.measurement(msg),
            Topic::Command if plot => self.command(msg),
            Topic::Tick if plot => self.tick(msg),
            Topic::Timing if plot => self.timing(msg),
            Topic::PlannerTiming if plot => self.planner_timing(msg),
            Topic::Event => self.event(msg),
            _ => Ok(()),
        }
    }

    /// Logs `values` to `plots/<group>/<source>`, naming the series on first use (their
    /// [`series::names`]).
    fn scalars(&mut self, path: &str, values: &[f64]) -> Result<(), VizError> {
        if !self.declared.contains(path) {
            let names =
                series::names(path).filter(|names| names.len() == values.len()).ok_or_else(
                    || VizError::Message(format!("{path}: no {} series names", values.len())),
                )?;
            self.rec
                .log_static(path, &rerun::SeriesLines::new().with_names(names.iter().copied()))
                .map_err(rerun)?;
            self.declared.insert(path.to_owned());
        }
        self.rec.log(path, &rerun::Scalars::new(values.iter().copied())).map_err(rerun)
    }

    fn truth(&mut self, msg: &Message, t: f64, plot: bool) -> Result<(), VizError> {
        let q = msg.f64s::<5>("q")?;
        if plot {
            let dq = msg.f64s::<5>("dq")?;
            self.scalars("plots/position/truth", &q[..2])?;
            self.scalars("plots/tilt/truth", &q[2..4])?;
            self.scalars("plots/yaw/truth", &q[4..])?;
            self.scalars("plots/velocity/truth", &dq[..2])?;
            let d = msg.f64s::<4>("disturbance")?;
            self.scalars("plots/disturbance/truth", &d)?;
            self.scalars("plots/energy/total", &[msg.f64("energy")?])?;
            self.scalars("plots/torque/push", &msg.f64s::<3>("push")?)?;
            if let Some(b) = self.scene.tilt_bound_rad {
                self.scalars("plots/tilt/bound", &[b, -b])?;
            }
        }
        if !self.scene.movers.is_empty() && self.movers.admit(t) {
            self.log_movers(t)?;
        }
        if self.pose.admit(t) {
            let p = self.scene.params;
            let r = body_rotation(q[2], q[3], q[4]);
            let translation = [q[0] as f32, q[1] as f32, p.r_b as f32];
            self.rec
                .log("world/ballbot", &rerun::Transform3D::from_translation(translation))
                .map_err(rerun)?;
            let columns = [0, 1, 2].map(|c| [0, 1, 2].map(|row| r[row][c] as f32));
            self.rec
                .log("world/ballbot/body", &rerun::Transform3D::from_mat3x3(columns))
                .map_err(rerun)?;
            let push = msg.f64s::<3>("push")?.map(|f| f * self.config.push_scale);
            self.rec
                .log(
                    "world/ballbot/push",
                    &rerun::Arrows3D::from_vectors([f32s(push)])
                        .with_origins([f32s(rotate(&r, [0.0, 0.0, p.l]))])
                        .with_colors([rerun::Color::from_rgb(220, 0, 220)]),
                )
                .map_err(rerun)?;
        }
        grow(&self.rec, &mut self.path, t, [q[0], q[1]])
    }

    fn reference(&mut self, msg: &Message, t: f64, plot: bool) -> Result<(), VizError> {
        let q = msg.f64s::<5>("q")?;
        if plot {
            let dq = msg.f64s::<5>("dq")?;
            self.scalars("plots/position/reference", &q[..2])?;
            self.scalars("plots/tilt/reference", &q[2..4])?;
            self.scalars("plots/yaw/reference", &q[4..])?;
            self.scalars("plots/velocity/reference", &dq[..2])?;
            self.scalars("plots/torque/feedforward", &msg.f64s::<3>("tau_ff")?)?;
        }
        if self.reference_point.admit(t) {
            self.rec
                .log(
                    "world/reference",
                    &rerun::Points3D::new([[q[0] as f32, q[1] as f32, 0.0]])
                        .with_radii([0.04])
                        .with_colors([rerun::Color::from_rgb(40, 160, 40)]),
                )
                .map_err(rerun)?;
        }
        grow(&self.rec, &mut self.reference_path, t, [q[0], q[1]])
    }

    fn estimate(&mut self, msg: &Message) -> Result<(), VizError> {
        let q = msg.f64s::<5>("q")?;
        let dq = msg.f64s::<5>("dq")?;
        self.scalars("plots/position/estimate", &q[..2])?;
        self.scalars("plots/tilt/estimate", &q[2..4])?;
        self.scalars("plots/yaw/estimate", &q[4..])?;
        self.scalars("plots/velocity/estimate", &dq[..2])?;
        self.scalars("plots/disturbance/estimate", &msg.f64s::<4>("disturbance")?)
    }

    fn measurement(&mut self, msg: &Message) -> Result<(), VizError> {
        let y = msg.f64s::<5>("y")?;
        self.scalars("plots/position/measured", &y[..2])?;
        self.scalars("plots/tilt/measured", &y[2..4])?;
        self.scalars("plots/yaw/measured", &y[4..])
    }

    fn command(&mut self, msg: &Message) -> Result<(), VizError> {
        self.scalars("plots/torque/wheels", &msg.f64s::<3>("tau")?)?;
        self.scalars("plots/torque/command", &msg.f64s::<3>("tau_v")?)?;
        self.scalars("plots/torque/nominal", &msg.f64s::<3>("nominal_tau_v")?)?;
        self.scalars("plots/safety/barrier", &[msg.f64("barrier")?])?;
        let flags = msg.u64("flags")?;
        let bit = |b: u64| if flags & b != 0 { 1.0 } else { 0.0 };
        let values = [
            bit(command_flags::QP_ACTIVE),
            bit(command_flags::QP_FALLBACK),
            bit(command_flags::SATURATED),
            bit(command_flags::SAFETY_FILTERED),
            bit(command_flags::OBSTACLE_RELAXED),
        ];
        self.scalars("plots/safety/flags", &values)?;
        self.obstacle_rows(msg)
    }

    /// The run's safety filter's obstacle rows (`[safety] filter = "tilt+obstacles"`): each
    /// row's margin `h` (the first is the nearest obstacle's) and multiplier, and how many
    /// tilt and obstacle rows bound the command.
    fn obstacle_rows(&mut self, msg: &Message) -> Result<(), VizError> {
        self.scalars("plots/safety/obstacle_margin", &msg.f64s::<4>("obstacle_margin")?)?;
        let z = msg.f64s::<4>("obstacle_multiplier")?;
        self.scalars("plots/safety/obstacle_multiplier", &z)?;
        let mask = msg.u64("active_rows")?;
        let tilt = f64::from((mask & 0xffff_ffff).count_ones());
        let obstacle = f64::from((mask >> 32).count_ones());
        self.scalars("plots/safety/active_rows", &[tilt, obstacle])
    }

    fn tick(&mut self, msg: &Message) -> Result<(), VizError> {
        self.scalars("plots/torque/applied", &msg.f64s::<3>("tau_v")?)
    }

    fn timing(&mut self, msg: &Message) -> Result<(), VizError> {
        let stages = msg.u64s::<4>("stage_ns")?;
        let ms = |ns: u64| ns as f64 * 1e-6;
        let values = [stages.map(ms).as_slice(), &[ms(msg.u64("step_ns")?)]].concat();
        self.scalars("plots/timing/wall", &values)
    }

    /// The solve time of a replanning cycle, beside the step timings.
    fn planner_timing(&mut self, msg: &Message) -> Result<(), VizError> {
        self.scalars("plots/timing/planner", &[msg.u64("solve_ns")? as f64 * 1e-6])
    }

    fn event(&mut self, msg: &Message) -> Result<(), VizError> {
        let kind = msg.u64("kind")?;
        let subject = msg.u64("subject")?;
        let (name, level) = event_kind(kind);
        let text = format!("{name} (instance {subject}): {}", msg.text("text")?);
        self.rec.log(EVENTS, &rerun::TextLog::new(text).with_level(level)).map_err(rerun)?;
        if kind == EventKind::DeadlineMiss as u64 {
            self.deadline_misses += 1;
            let count = [self.deadline_misses as f64];
            self.scalars("plots/deadline_misses/count", &count)?;
        }
        Ok(())
    }

    /// Completes the paths with their newest points and flushes the stream.
    pub fn finish(mut self) -> Result<(), VizError> {
        for path in [&mut self.path, &mut self.reference_path] {
            if let Some(last) = path.last.filter(|p| path.points.last() != Some(p)) {
                path.points.push(last);
                log_path(&self.rec, path)?;
            }
        }
        self.rec.flush_with_timeout(FLUSH_TIMEOUT).map_err(|e| {
            // Dropping the last handle of a stream whose viewer is gone joins a sender thread
            // that never returns: keep one handle for the rest of the process instead.
            std::mem::forget(self.rec.clone());
            VizError::Rerun(e.to_string())
        })
    }
}

/// Records the newest position of a path and, when due, appends it and logs the strip.
fn grow(rec: &RecordingStream, path: &mut Path, t: f64, xy: [f64; 2]) -> Result<(), VizError> {
    let point = [xy[0] as f32, xy[1] as f32, 0.0];
    path.last = Some(point);
    if !path.thinning.admit(t) {
        return Ok(());
    }
    path.points.push(point);
    log_path(rec, path)
}

fn log_path(rec: &RecordingStream, path: &Path) -> Result<(), VizError> {
    let strip = rerun::LineStrip3D::from_iter(path.points.iter().copied());
    let strips = rerun::LineStrips3D::new([strip]).with_colors([path.color]).with_radii([0.01]);
    rec.log(path.entity, &strips).map_err(rerun)
}

/// Display name and text-log level of an [`EventKind`] number.
pub(crate) fn event_kind(kind: u64) -> (&'static str, &'static str) {
    use rerun::TextLogLevel as L;
    const KINDS: [(EventKind, &str, &str); 8] = [
        (EventKind::DeadlineMiss, "deadline miss", L::WARN),
        (EventKind::CommandRefused, "command refused", L::WARN),
        (EventKind::Fallback, "fallback", L::WARN),
        (EventKind::Swap, "swap", L::INFO),
        (EventKind::ComponentFault, "component fault", L::ERROR),
        (EventKind::ComponentStart, "component start", L::INFO),
        (EventKind::LogBackpressure, "log backpressure", L::WARN),
        (EventKind::Info, "info", L::INFO),
    ];
    KINDS
        .iter()
        .find(|(k, _, _)| *k as u64 == kind)
        .map_or(("unknown event", L::WARN), |(_, name, level)| (name, level))
}
