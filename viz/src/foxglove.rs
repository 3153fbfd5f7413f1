//! [`FoxgloveView`]: the run in Foxglove's well-known schemas, written into the MCAP file beside
//! our own channels (a [`recording::DerivedChannels`], computed on the recorder's thread), so
//! that Foxglove's 3D panel and Rerun's own MCAP import show the robot without our code.
//!
//! Channels (all messages at the simulated time of the sample they come from, no wall clock,
//! so they repeat bit for bit between runs):
//! - `/tf` (`foxglove.FrameTransforms`): `world` -> `ball` (the ball centre `x, y, r_b`) ->
//!   `body` (the rotation `R = Rz(phi_z) Ry(phi_y) Rx(phi_x)` of the model) -> `wheel_1`,
//!   `wheel_2`, `wheel_3` (each wheel's centre, z axis along its axle), every
//!   [`VIEW_PERIOD`] of simulated time;
//! - `/pose` (`foxglove.PosesInFrame`): the ball centre with the body's orientation in
//!   `world`, every [`VIEW_PERIOD`];
//! - `/scene` (`foxglove.SceneUpdate`): once, at log time 0, the static entities (the ball,
//!   body and wheels locked to their frames, each obstacle as a polygon extruded to
//!   [`OBSTACLE_HEIGHT`], the RRT* tree, the waypoints); then every [`PATH_PUBLISH_PERIOD`]
//!   the actual (`/truth`) and reference (`/reference`) paths as line strips with a point
//!   every [`PATH_POINT_PERIOD`];
//! - `/log` (`foxglove.Log`): every `/event` (not `/event/wall`) as a line with its level;
//! - `/obstacles` (`foxglove.SceneUpdate`, only in a run with movers): every [`MOVER_PERIOD`]
//!   of simulated time, each mover `mover/<i>` as an upright cylinder of its disc's diameter
//!   and [`MOVER_HEIGHT`], centred at its position at that time.

use foxglove::messages::{
    Color, CubePrimitive, CylinderPrimitive, FrameTransform, FrameTransforms, LinePrimitive, Log,
    Point3, Pose, PosesInFrame, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, Timestamp,
    TriangleListPrimitive, Vector3, line_primitive, log,
};
use recording::{DerivedChannel, DerivedChannels, Emit, Sample};

use super::VizError;
use super::scene::{MOVER_PERIOD, Scene, body_rotation, quaternion_from_z, wheels};
use super::sink::{MOVER_HEIGHT, event_kind};

/// Period of `/tf` and `/pose` in simulated time \[s\] (50 Hz, a viewing rate).
pub const VIEW_PERIOD: f64 = 0.02;
/// Spacing in time of the points of the path line strips \[s\].
pub const PATH_POINT_PERIOD: f64 = 0.1;
/// Period of the `/scene` updates of the paths \[s\].
pub const PATH_PUBLISH_PERIOD: f64 = 1.0;
/// Height the obstacle polygons are extruded to \[m\].
pub const OBSTACLE_HEIGHT: f64 = 0.3;

/// The frames of `/tf`, root first.
pub const FRAMES: [&str; 6] = ["world", "ball", "body", "wheel_1", "wheel_2", "wheel_3"];

/// The channels in the order of [`FoxgloveView::channels`].
const TF: usize = 0;
const SCENE: usize = 1;
const POSE: usize = 2;
const LOG: usize = 3;
const OBSTACLES: usize = 4;

/// A growing path: a point per [`PATH_POINT_PERIOD`] with its time \[s\].
struct PathPoints {
    points: Vec<(f64, Point3)>,
    next: f64,
}

impl PathPoints {
    fn new() -> Self {
        Self { points: Vec::new(), next: f64::NEG_INFINITY }
    }

    /// Records the position at `t` when a point is due.
    fn push(&mut self, t: f64, x: f64, y: f64) {
        if due(t, &mut self.next, PATH_POINT_PERIOD) {
            self.points.push((t, Point3 { x, y, z: 0.0 }));
        }
    }

    /// The points up to `now` (the planner may have logged references beyond it), then `head`.
    fn strip(&self, now: f64, head: Option<Point3>) -> Vec<Point3> {
        let mut points: Vec<Point3> =
            self.points.iter().take_while(|(t, _)| *t <= now).map(|(_, p)| *p).collect();
        if let Some(head) = head.filter(|p| points.last() != Some(p)) {
            points.push(head);
        }
        points
    }
}

/// Whether `t` has reached `next`; if so, moves `next` on by `period`. Simulated times are
/// `k dt`, which may fall a rounding error short of the due time: 1 ns of tolerance.
fn due(t: f64, next: &mut f64, period: f64) -> bool {
    if t + 1e-9 < *next {
        return false;
    }
    *next = t + period;
    true
}

/// The run in Foxglove's schemas (see the module doc).
pub struct FoxgloveView {
    scene: Scene,
    /// Each wheel's pose in the body frame.
    wheel_poses: [Pose; 3],
    static_sent: bool,
    next_view: f64,
    next_paths: f64,
    next_movers: f64,
    actual: PathPoints,
    reference: PathPoints,
    /// Log time \[ns\] and position of the newest `/truth` sample: the paths' time and head.
    newest_truth: Option<(u64, Point3)>,
    buf: Vec<u8>,
}

impl FoxgloveView {
    /// The view of a run with this static scene.
    pub fn new(scene: Scene) -> Result<Self, VizError> {
        scene.validate()?;
        let wheel_poses = wheels(&scene.params).map(|w| pose(w.centre, quaternion_from_z(w.axle)));
        Ok(Self {
            scene,
            wheel_poses,
            static_sent: false,
            next_view: f64::NEG_INFINITY,
            next_paths: f64::NEG_INFINITY,
            next_movers: f64::NEG_INFINITY,
            actual: PathPoints::new(),
            reference: PathPoints::new(),
            newest_truth: None,
            buf: Vec::with_capacity(1024),
        })
    }

    /// Encodes `message` and emits it on `channel` at log time `time_ns`.
    fn emit(
        &mut self,
        emit: &mut Emit<'_>,
        channel: usize,
        time_ns: u64,
        message: &impl prost::Message,
    ) {
        self.buf.clear();
        message.encode(&mut self.buf).expect("a Vec grows as needed");
        emit(channel, time_ns, &self.buf);
    }

    /// The `/tf` and `/pose` messages of the true state `q` at `time_ns`.
    fn view(&mut self, emit: &mut Emit<'_>, time_ns: u64, q: &[f64; 5]) {
        let timestamp = Some(timestamp(time_ns));
        let r = body_rotation(q[2], q[3], q[4]);
        let orientation = quaternion_of(&r);
        let ball = [q[0], q[1], self.scene.params.r_b];
        let transform = |parent: &str, child: &str, pose: &Pose| FrameTransform {
            timestamp,
            parent_frame_id: parent.to_owned(),
            child_frame_id: child.to_owned(),
            translation: pose.position,
            rotation: pose.orientation,
        };
        let mut transforms = vec![
            transform(FRAMES[0], FRAMES[1], &pose(ball, [0.0, 0.0, 0.0, 1.0])),
            transform(FRAMES[1], FRAMES[2], &pose([0.0; 3], orientation)),
        ];
        for (frame, wheel) in FRAMES[3..].iter().zip(&self.wheel_poses) {
            transforms.push(transform(FRAMES[2], frame, wheel));
        }
        self.emit(emit, TF, time_ns, &FrameTransforms { transforms });
        let poses = vec![pose(ball, orientation)];
        let message = PosesInFrame { timestamp, frame_id: FRAMES[0].to_owned(), poses };
        self.emit(emit, POSE, time_ns, &message);
    }

    /// The `/obstacles` update of the movers at `time_ns`.
    fn movers(&mut self, emit: &mut Emit<'_>, time_ns: u64) {
        let t = time_ns as f64 * 1e-9;
        let identity = [0.0, 0.0, 0.0, 1.0];
        let entities = (self.scene.movers.iter().enumerate())
            .filter_map(|(i, m)| m.at(t).map(|c| (i, m.radius, c)))
            .map(|(i, r, c)| SceneEntity {
                cylinders: vec![CylinderPrimitive {
                    pose: Some(pose([c[0], c[1], MOVER_HEIGHT / 2.0], identity)),
                    size: Some(Vector3 { x: 2.0 * r, y: 2.0 * r, z: MOVER_HEIGHT }),
                    bottom_scale: 1.0,
                    top_scale: 1.0,
                    color: Some(color(200, 40, 120)),
                }],
                ..entity(time_ns, FRAMES[0], &format!("mover/{i}"))
            })
            .collect();
        self.emit(emit, OBSTACLES, time_ns, &SceneUpdate { deletions: Vec::new(), entities });
    }

    /// The `/scene` update of the two paths, at the newest `/truth` sample.
    fn paths(&mut self, emit: &mut Emit<'_>) {
        let Some((time_ns, head)) = self.newest_truth else {
            return;
        };
        let now = time_ns as f64 * 1e-9;
        let entities = [
            ("path/actual", self.actual.strip(now, Some(head)), color(30, 110, 230)),
            ("path/reference", self.reference.strip(now, None), color(40, 160, 40)),
        ]
        .into_iter()
        .filter(|(_, points, _)| !points.is_empty())
        .map(|(id, points, c)| SceneEntity {
            lines: vec![line(line_primitive::Type::LineStrip, points, c, 0.01)],
            ..entity(time_ns, FRAMES[0], id)
        })
        .collect();
        self.emit(emit, SCENE, time_ns, &SceneUpdate { deletions: Vec::new(), entities });
    }
}

impl DerivedChannels for FoxgloveView {
    fn channels(&self) -> Vec<DerivedChannel> {
        let mut channels = vec![
            channel::<FrameTransforms>("/tf"),
            channel::<SceneUpdate>("/scene"),
            channel::<PosesInFrame>("/pose"),
            channel::<Log>("/log"),
        ];
        if !self.scene.movers.is_empty() {
            channels.push(channel::<SceneUpdate>("/obstacles"));
        }
        channels
    }

    fn derive(&mut self, sample: &Sample, log_time_ns: u64, emit: &mut Emit<'_>) {
        if !self.static_sent {
            self.static_sent = true;
            let entities = static_entities(&self.scene);
            self.emit(emit, SCENE, 0, &SceneUpdate { deletions: Vec::new(), entities });
        }
        let t = log_time_ns as f64 * 1e-9;
        match sample {
            Sample::Truth(truth) => {
                if due(t, &mut self.next_view, VIEW_PERIOD) {
                    self.view(emit, log_time_ns, &truth.q);
                }
                if !self.scene.movers.is_empty() && due(t, &mut self.next_movers, MOVER_PERIOD) {
                    self.movers(emit, log_time_ns);
                }
                self.actual.push(t, truth.q[0], truth.q[1]);
                let head = Point3 { x: truth.q[0], y: truth.q[1], z: 0.0 };
                self.newest_truth = Some((log_time_ns, head));
                if due(t, &mut self.next_paths, PATH_PUBLISH_PERIOD) {
                    self.paths(emit);
                }
            }
            Sample::Reference(reference) => self.reference.push(t, reference.q[0], reference.q[1]),
            Sample::Event(event) if !sample.is_wall_clock() => {
                let (name, level) = event_kind(event.kind);
                let message = format!("{name} (instance {}): {}", event.subject.0, event.text());
                let log = Log {
                    timestamp: Some(timestamp(log_time_ns)),
                    level: log_level(level) as i32,
                    message,
                    name: format!("instance {}", event.header.sender.0),
                    file: String::new(),
                    line: 0,
                };
                self.emit(emit, LOG, log_time_ns, &log);
            }
            _ => {}
        }
    }

    fn finish(&mut self, emit: &mut Emit<'_>) {
        self.paths(emit);
    }
}

/// The declaration of a channel of Foxglove type `T` (schema and encoding from the `foxglove`
/// crate).
fn channel<T: foxglove::Encode>(topic: &str) -> DerivedChannel {
    let schema = T::get_schema().expect("every Foxglove message type has a schema");
    DerivedChannel {
        topic: topic.to_owned(),
        schema_name: schema.name,
        schema_encoding: schema.encoding,
        schema_data: schema.data.into_owned(),
        message_encoding: T::get_message_encoding(),
    }
}

/// The level of a Rerun text-log level name (the levels of [`event_kind`]).
fn log_level(rerun_level: &str) -> log::Level {
    match rerun_level {
        rerun::TextLogLevel::ERROR => log::Level::Error,
        rerun::TextLogLevel::WARN => log::Level::Warning,
        rerun::TextLogLevel::DEBUG => log::Level::Debug,
        _ => log::Level::Info,
    }
}

/// The static entities (at time 0): robot parts locked to their frames, obstacles, tree,
/// waypoints.
fn static_entities(scene: &Scene) -> Vec<SceneEntity> {
    let t = 0;
    let p = &scene.params;
    let identity = [0.0, 0.0, 0.0, 1.0];
    let locked = |frame: &str, id: &str| SceneEntity { frame_locked: true, ..entity(t, frame, id) };
    let d = 2.0 * p.r_b;
    let ball = SceneEntity {
        spheres: vec![SpherePrimitive {
            pose: Some(pose([0.0; 3], identity)),
            size: Some(Vector3 { x: d, y: d, z: d }),
            color: Some(color(200, 60, 60)),
        }],
        ..locked(FRAMES[1], "ball")
    };
    // The body: a box from the top of the ball to twice the CoM height (as in our Rerun view).
    let (bottom, top) = (p.r_b, 2.0 * p.l);
    let body = SceneEntity {
        cubes: vec![CubePrimitive {
            pose: Some(pose([0.0, 0.0, (bottom + top) / 2.0], identity)),
            size: Some(Vector3 { x: d, y: d, z: top - bottom }),
            color: Some(color(150, 150, 160)),
        }],
        ..locked(FRAMES[2], "body")
    };
    let w = 2.0 * p.r_w;
    let wheels = FRAMES[3..].iter().map(|frame| SceneEntity {
        cylinders: vec![CylinderPrimitive {
            pose: Some(pose([0.0; 3], identity)),
            size: Some(Vector3 { x: w, y: w, z: 0.3 * p.r_w }),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: Some(color(40, 40, 40)),
        }],
        ..locked(frame, frame)
    });
    let obstacles = scene.obstacles.iter().enumerate().map(|(i, polygon)| SceneEntity {
        triangles: vec![TriangleListPrimitive {
            pose: Some(pose([0.0; 3], identity)),
            points: extruded(polygon, OBSTACLE_HEIGHT),
            color: Some(color(230, 140, 20)),
            colors: Vec::new(),
            indices: Vec::new(),
        }],
        ..entity(t, FRAMES[0], &format!("obstacle/{i}"))
    });
    let mut entities: Vec<SceneEntity> = [ball, body].into_iter().chain(wheels).collect();
    entities.extend(obstacles);
    if !scene.tree_edges.is_empty() {
        let points = scene.tree_edges.iter().flatten().map(|v| point(*v)).collect();
        entities.push(SceneEntity {
            lines: vec![line(line_primitive::Type::LineList, points, color(120, 120, 200), 0.002)],
            ..entity(t, FRAMES[0], "rrt/tree")
        });
    }
    if !scene.waypoints.is_empty() {
        let spheres = scene.waypoints.iter().map(|v| SpherePrimitive {
            pose: Some(pose([v[0], v[1], 0.0], identity)),
            size: Some(Vector3 { x: 0.06, y: 0.06, z: 0.06 }),
            color: Some(color(40, 160, 40)),
        });
        entities.push(SceneEntity {
            spheres: spheres.collect(),
            ..entity(t, FRAMES[0], "rrt/waypoints")
        });
    }
    entities
}

/// The triangles of a convex floor polygon extruded to `height`: two per side wall and a fan
/// for the top.
fn extruded(polygon: &[[f64; 2]], height: f64) -> Vec<Point3> {
    let at = |v: [f64; 2], z: f64| Point3 { x: v[0], y: v[1], z };
    let mut points = Vec::with_capacity(polygon.len() * 9);
    for (i, a) in polygon.iter().enumerate() {
        let b = polygon[(i + 1) % polygon.len()];
        points.extend([at(*a, 0.0), at(b, 0.0), at(b, height)]);
        points.extend([at(*a, 0.0), at(b, height), at(*a, height)]);
    }
    for pair in polygon[1..].windows(2) {
        points.extend([at(polygon[0], height), at(pair[0], height), at(pair[1], height)]);
    }
    points
}

/// A scene entity at `time_ns` in `frame`, kept until replaced (no lifetime).
fn entity(time_ns: u64, frame: &str, id: &str) -> SceneEntity {
    SceneEntity {
        timestamp: Some(timestamp(time_ns)),
        frame_id: frame.to_owned(),
        id: id.to_owned(),
        ..Default::default()
    }
}

fn line(
    kind: line_primitive::Type,
    points: Vec<Point3>,
    c: Color,
    thickness: f64,
) -> LinePrimitive {
    LinePrimitive {
        r#type: kind as i32,
        pose: Some(pose([0.0; 3], [0.0, 0.0, 0.0, 1.0])),
        thickness,
        scale_invariant: false,
        points,
        color: Some(c),
        colors: Vec::new(),
        indices: Vec::new(),
    }
}

fn point(v: [f64; 2]) -> Point3 {
    Point3 { x: v[0], y: v[1], z: 0.0 }
}

fn pose(position: [f64; 3], q: [f64; 4]) -> Pose {
    Pose {
        position: Some(Vector3 { x: position[0], y: position[1], z: position[2] }),
        orientation: Some(Quaternion { x: q[0], y: q[1], z: q[2], w: q[3] }),
    }
}

fn color(r: u8, g: u8, b: u8) -> Color {
    Color { r: f64::from(r) / 255.0, g: f64::from(g) / 255.0, b: f64::from(b) / 255.0, a: 1.0 }
}

/// A log time \[ns\] (the simulated time) as a timestamp.
fn timestamp(time_ns: u64) -> Timestamp {
    Timestamp::new((time_ns / 1_000_000_000) as u32, (time_ns % 1_000_000_000) as u32)
}

/// The unit quaternion `[x, y, z, w]` of a rotation matrix (row-major; Shepperd's method, the
/// largest of the four candidates for numerical safety).
pub fn quaternion_of(m: &[[f64; 3]; 3]) -> [f64; 4] {
    let trace = m[0][0] + m[1][1] + m[2][2];
    let q = if trace > 0.0 {
        let s = 2.0 * (trace + 1.0).sqrt();
        [(m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s, s / 4.0]
    } else if m[0][0] > m[1][1] && m[0][0] > m[2][2] {
        let s = 2.0 * (1.0 + m[0][0] - m[1][1] - m[2][2]).sqrt();
        [s / 4.0, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s, (m[2][1] - m[1][2]) / s]
    } else if m[1][1] > m[2][2] {
        let s = 2.0 * (1.0 + m[1][1] - m[0][0] - m[2][2]).sqrt();
        [(m[0][1] + m[1][0]) / s, s / 4.0, (m[1][2] + m[2][1]) / s, (m[0][2] - m[2][0]) / s]
    } else {
        let s = 2.0 * (1.0 + m[2][2] - m[0][0] - m[1][1]).sqrt();
        [(m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, s / 4.0, (m[1][0] - m[0][1]) / s]
    };
    let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    q.map(|c| c / n)
}
