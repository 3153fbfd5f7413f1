//! What the viewer needs besides the samples: the robot's dimensions and the planning problem
//! (obstacles, RRT* tree, waypoints), and the geometry of the body and wheels.

use std::collections::BTreeMap;

use model::Params;
use serde::{Deserialize, Serialize};

use super::VizError;
use super::blueprint::MapFrame;

/// Name of the MCAP metadata record that carries a [`Scene`] (key `json`), so that a replay
/// shows the same static geometry as the live run.
pub const SCENE_METADATA: &str = "ballbot.scene";

/// The static part of the view, drawn once.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// Robot parameters (Table 1): ball radius, body CoM height, wheel geometry.
    pub params: Params,
    /// Tilt bound `theta_max` of the safety filter \[rad\], drawn as a constant series.
    pub tilt_bound_rad: Option<f64>,
    /// The run's simulated duration \[s\]: the end of the plots' time axes
    /// ([`crate::legend::time_axis`]; none: the viewer fits the axes to the data).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
    /// Obstacles as closed polygons on the floor, vertices `[x, y]` \[m\].
    pub obstacles: Vec<Vec<[f64; 2]>>,
    /// Edges of the RRT* tree, `[from, to]` \[m\].
    pub tree_edges: Vec<[[f64; 2]; 2]>,
    /// Waypoints of the planned route \[m\].
    pub waypoints: Vec<[f64; 2]>,
    /// The moving obstacles (`[[planner.movers]]`), sampled over the run.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub movers: Vec<MoverTrack>,
}

/// Period of a [`MoverTrack`]'s samples in simulated time \[s\]: the rate (10 Hz) at which
/// the movers are recorded on `/obstacles` and drawn in Rerun.
pub const MOVER_PERIOD: f64 = 0.1;

/// A moving obstacle's disc, its centre sampled every [`MOVER_PERIOD`] from `t = 0`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MoverTrack {
    /// Radius of the disc \[m\].
    pub radius: f64,
    /// Centre at `t = k MOVER_PERIOD` \[m\].
    pub centres: Vec<[f64; 2]>,
}

impl MoverTrack {
    /// The sample due at `t` (the newest at or before it, 1 ns of tolerance; the last one after
    /// the track's end), if the track has any.
    pub fn at(&self, t: f64) -> Option<[f64; 2]> {
        let k = ((t + 1e-9) / MOVER_PERIOD).floor().max(0.0) as usize;
        self.centres.get(k).or(self.centres.last()).copied()
    }
}

impl Scene {
    /// A scene with the robot only (no tilt bound, no planning problem).
    pub fn new(params: Params) -> Self {
        Self {
            params,
            tilt_bound_rad: None,
            duration_s: None,
            obstacles: Vec::new(),
            tree_edges: Vec::new(),
            waypoints: Vec::new(),
            movers: Vec::new(),
        }
    }

    /// Checks that every value is finite and every obstacle a polygon.
    pub fn validate(&self) -> Result<(), VizError> {
        let bad = |what: String| Err(VizError::BadScene(what));
        let p = &self.params;
        for (name, v) in [("r_b", p.r_b), ("r_w", p.r_w), ("l", p.l)] {
            if !(v.is_finite() && v > 0.0) {
                return bad(format!("params.{name} = {v} must be positive"));
            }
        }
        if let Some(b) = self.tilt_bound_rad
            && !(b.is_finite() && b > 0.0)
        {
            return bad(format!("tilt_bound_rad = {b} must be positive"));
        }
        if let Some(d) = self.duration_s
            && !(d.is_finite() && d > 0.0)
        {
            return bad(format!("duration_s = {d} must be positive"));
        }
        for (i, polygon) in self.obstacles.iter().enumerate() {
            if polygon.len() < 3 {
                return bad(format!("obstacle {i} has {} vertices, needs 3", polygon.len()));
            }
        }
        if let Some(m) = self.movers.iter().find(|m| !(m.radius.is_finite() && m.radius > 0.0)) {
            return bad(format!("mover radius {} must be positive", m.radius));
        }
        let points = self.obstacles.iter().flatten().chain(self.tree_edges.iter().flatten());
        let centres = self.movers.iter().flat_map(|m| &m.centres);
        if let Some(p) =
            points.chain(&self.waypoints).chain(centres).find(|p| !p.iter().all(|v| v.is_finite()))
        {
            return bad(format!("point {p:?} is not finite"));
        }
        Ok(())
    }

    /// The scene as a metadata map (`json` = the scene as JSON) for [`SCENE_METADATA`].
    pub fn to_metadata(&self) -> Result<BTreeMap<String, String>, VizError> {
        let json = serde_json::to_string(self).map_err(|e| VizError::BadScene(e.to_string()))?;
        Ok(BTreeMap::from([("json".to_owned(), json)]))
    }

    /// The scene stored by [`Scene::to_metadata`].
    pub fn from_metadata(metadata: &BTreeMap<String, String>) -> Result<Self, VizError> {
        let json = metadata
            .get("json")
            .ok_or_else(|| VizError::BadScene(format!("{SCENE_METADATA} has no `json` entry")))?;
        let scene: Self = serde_json::from_str(json)
            .map_err(|e| VizError::BadScene(format!("{SCENE_METADATA}: {e}")))?;
        scene.validate()?;
        Ok(scene)
    }

    /// The floor the map shows: the box around the start (the origin), the obstacles, the RRT*
    /// tree and the waypoints, [`MAP_MARGIN`] wider on every side.
    pub fn map_frame(&self) -> MapFrame {
        let points = self.obstacles.iter().flatten().chain(self.tree_edges.iter().flatten());
        let (lo, hi) =
            points.chain(&self.waypoints).fold(([0.0_f64; 2], [0.0_f64; 2]), |(lo, hi), p| {
                ([lo[0].min(p[0]), lo[1].min(p[1])], [hi[0].max(p[0]), hi[1].max(p[1])])
            });
        let half = (0..2).map(|i| (hi[i] - lo[i]) / 2.0).fold(0.0, f64::max);
        MapFrame { centre: [0, 1].map(|i| (lo[i] + hi[i]) / 2.0), half_width: half + MAP_MARGIN }
    }
}

/// Free floor the map shows around the scene's extent \[m\] (a balancing robot alone gets a
/// square this wide on each side of the origin).
pub const MAP_MARGIN: f64 = 1.0;

/// Body rotation `R = Rz(phi_z) Ry(phi_y) Rx(phi_x)` (row-major), the convention of the model:
/// the body's centre of mass is at the ball centre `+ R [0, 0, l]`.
pub fn body_rotation(phi_x: f64, phi_y: f64, phi_z: f64) -> [[f64; 3]; 3] {
    let (sx, cx) = phi_x.sin_cos();
    let (sy, cy) = phi_y.sin_cos();
    let (sz, cz) = phi_z.sin_cos();
    [
        [cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx],
        [sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx],
        [-sy, cy * sx, cy * cx],
    ]
}

/// `m v`.
pub fn rotate(m: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|r| m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2])
}

/// One omniwheel in the body frame (origin at the ball centre).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wheel {
    /// Wheel centre: on the ray to the contact point (zenith `alpha`, azimuth `i beta`), at
    /// distance `r_b + r_w` from the ball centre \[m\].
    pub centre: [f64; 3],
    /// Unit axle direction: normal to the plane spanned by the contact ray and the azimuthal
    /// drive direction.
    pub axle: [f64; 3],
}

/// The three omniwheels (Table 1's `alpha`, `beta`, `r_b`, `r_w`).
pub fn wheels(params: &Params) -> [Wheel; 3] {
    let (sa, ca) = params.alpha().sin_cos();
    [0.0, 1.0, 2.0].map(|i: f64| {
        let (sb, cb) = (i * params.beta()).sin_cos();
        let ray = [sa * cb, sa * sb, ca];
        let drive = [-sb, cb, 0.0];
        let axle = [
            ray[1] * drive[2] - ray[2] * drive[1],
            ray[2] * drive[0] - ray[0] * drive[2],
            ray[0] * drive[1] - ray[1] * drive[0],
        ];
        let d = params.r_b + params.r_w;
        Wheel { centre: ray.map(|c| c * d), axle }
    })
}

/// The unit quaternion `[x, y, z, w]` that turns the z axis onto the unit vector `to`.
pub fn quaternion_from_z(to: [f64; 3]) -> [f64; 4] {
    // q = (z x to, 1 + z . to), normalised; for `to` = -z any half turn about x.
    let w = 1.0 + to[2];
    if w < 1e-9 {
        return [1.0, 0.0, 0.0, 0.0];
    }
    let q = [-to[1], to[0], 0.0, w];
    let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    q.map(|c| c / n)
}
