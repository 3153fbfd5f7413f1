//! The viewer layout sent with every stream (live and `ballbot replay`): one tab per concern
//! ([`TABS`]), each with a few wide views, each plot with few series (reference against truth,
//! estimate against truth); its legend (top left, [`crate::blueprint`]) sits in a band of the
//! time axis before `t = 0` ([`crate::legend`]), clear of the curves at 1600 x 1000.

/// One view of a tab.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Panel {
    /// The 3D scene (origin `world`).
    Scene,
    /// The same scene seen from straight above (x right, y up): the map.
    Map,
    /// The event log.
    Events,
    /// A time series view: its name and the entity paths it shows (a trailing `/**` takes a
    /// whole subtree; a leading `-` takes the path out again).
    Plot(&'static str, &'static [&'static str]),
}

/// A tab: its name, its rows of views top to bottom (a row's views side by side) and the rows'
/// height shares.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tab {
    /// The tab's title.
    pub name: &'static str,
    /// The rows, top to bottom; each row's views left to right.
    pub rows: &'static [&'static [Panel]],
    /// The rows' relative heights.
    pub shares: &'static [f32],
}

impl Tab {
    /// The tab's views, row by row.
    pub fn panels(&self) -> impl Iterator<Item = &'static Panel> {
        self.rows.iter().flat_map(|row| row.iter())
    }
}

/// The tabs, by concern (the time series are the `plots/<group>/<source>` entities of
/// [`crate::sink`]).
pub const TABS: [Tab; 6] = [
    Tab {
        name: "scene",
        rows: &[&[Panel::Scene, Panel::Map], &[Panel::Plot("energy", &["plots/energy/**"])]],
        shares: &[4.0, 1.0],
    },
    Tab {
        name: "tilt and barrier",
        rows: &[
            &[Panel::Plot(
                "tilt against the bound",
                &["plots/tilt/truth", "plots/tilt/reference", "plots/tilt/bound"],
            )],
            &[
                Panel::Plot(
                    "tilt barrier and active rows",
                    &["plots/safety/barrier", "plots/safety/active_rows"],
                ),
                Panel::Plot(
                    "obstacle margins and multipliers",
                    &["plots/safety/obstacle_margin", "plots/safety/obstacle_multiplier"],
                ),
            ],
        ],
        shares: &[1.0, 1.0],
    },
    Tab {
        name: "tracking",
        rows: &[
            &[Panel::Plot("x, y", &["plots/position/reference", "plots/position/truth"])],
            &[Panel::Plot("yaw", &["plots/yaw/reference", "plots/yaw/truth"])],
            &[Panel::Plot("velocity", &["plots/velocity/reference", "plots/velocity/truth"])],
        ],
        shares: &[1.0, 1.0, 1.0],
    },
    Tab {
        name: "torques and saturation",
        rows: &[
            &[Panel::Plot("wheel torques", &["plots/torque/wheels"])],
            &[Panel::Plot(
                "virtual torques: command against nominal",
                &["plots/torque/command", "plots/torque/nominal"],
            )],
            &[
                Panel::Plot("virtual torques applied", &["plots/torque/applied"]),
                Panel::Plot("feedforward", &["plots/torque/feedforward"]),
            ],
            &[
                Panel::Plot("push", &["plots/torque/push"]),
                Panel::Plot("QP and saturation", &["plots/safety/flags"]),
            ],
        ],
        shares: &[1.0, 1.0, 1.0, 1.0],
    },
    Tab {
        name: "observer",
        rows: &[
            &[Panel::Plot("disturbance: ESO against truth", &["plots/disturbance/**"])],
            &[
                Panel::Plot(
                    "position: estimate, measured, truth",
                    &["plots/position/estimate", "plots/position/measured", "plots/position/truth"],
                ),
                Panel::Plot(
                    "tilt: estimate, measured, truth",
                    &["plots/tilt/estimate", "plots/tilt/measured", "plots/tilt/truth"],
                ),
            ],
            &[
                Panel::Plot(
                    "yaw: estimate, measured, truth",
                    &["plots/yaw/estimate", "plots/yaw/measured", "plots/yaw/truth"],
                ),
                Panel::Plot(
                    "velocity: estimate, truth",
                    &["plots/velocity/estimate", "plots/velocity/truth"],
                ),
            ],
        ],
        shares: &[1.0, 1.0, 1.0],
    },
    Tab {
        name: "timing and events",
        rows: &[
            &[
                Panel::Plot("stage times", &["plots/timing/**"]),
                Panel::Plot("deadline misses", &["plots/deadline_misses/**"]),
            ],
            &[Panel::Events],
        ],
        shares: &[1.0, 1.0],
    },
];

/// Whether the entity `path` is shown by a view with these `contents`.
pub fn shows(contents: &[&str], path: &str) -> bool {
    let matches = |query: &str| match query.strip_suffix("/**") {
        Some(root) => path == root || path.starts_with(&format!("{root}/")),
        None => path == query,
    };
    let included = contents.iter().filter(|q| !q.starts_with('-')).any(|q| matches(q));
    let excluded = contents.iter().filter_map(|q| q.strip_prefix('-')).any(matches);
    included && !excluded
}

/// Rerun's query expression of one entry of a [`Panel::Plot`]'s contents.
pub(crate) fn query(entry: &str) -> String {
    match entry.strip_prefix('-') {
        Some(path) => format!("- /{path}"),
        None => format!("+ /{entry}"),
    }
}
