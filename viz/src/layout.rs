//! The viewer layout sent with every stream (live and `ballbot replay`): one tab per concern
//! ([`TABS`]), each with a few full-width views stacked, so that every plot is wide and its
//! legend (in a corner) stays clear of most of the curves.

use rerun::blueprint::components::PanelState;
use rerun::blueprint::{
    Blueprint, BlueprintPanel, ContainerLike, SelectionPanel, Spatial3DView, Tabs, TextLogView,
    TimeSeriesView, Vertical,
};

use super::sink::{EVENTS, WORLD};

/// One view of a tab.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Panel {
    /// The 3D scene (origin `world`).
    Scene,
    /// The event log.
    Events,
    /// A time series view: its name and the entity paths it shows (a trailing `/**` takes a
    /// whole subtree; a leading `-` takes the path out again).
    Plot(&'static str, &'static [&'static str]),
}

/// A tab: its name, its views top to bottom and their height shares.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tab {
    /// The tab's title.
    pub name: &'static str,
    /// The views, top to bottom.
    pub panels: &'static [Panel],
    /// Their relative heights.
    pub shares: &'static [f32],
}

/// The tabs, by concern (the time series are the `plots/<group>/<source>` entities of
/// [`crate::sink`]).
pub const TABS: [Tab; 6] = [
    Tab {
        name: "scene",
        panels: &[Panel::Scene, Panel::Plot("energy", &["plots/energy/**"])],
        shares: &[4.0, 1.0],
    },
    Tab {
        name: "tilt and barrier",
        panels: &[
            Panel::Plot("tilt against the bound", &["plots/tilt/**"]),
            Panel::Plot("barrier", &["plots/safety/**", "-plots/safety/flags"]),
        ],
        shares: &[1.0, 1.0],
    },
    Tab {
        name: "tracking",
        panels: &[
            Panel::Plot("x, y", &["plots/position/**"]),
            Panel::Plot("yaw", &["plots/yaw/**"]),
            Panel::Plot("velocity", &["plots/velocity/**"]),
        ],
        shares: &[1.0, 1.0, 1.0],
    },
    Tab {
        name: "torques and saturation",
        panels: &[
            Panel::Plot("wheel torques", &["plots/torque/wheels"]),
            Panel::Plot(
                "virtual torques",
                &[
                    "plots/torque/command",
                    "plots/torque/nominal",
                    "plots/torque/applied",
                    "plots/torque/feedforward",
                ],
            ),
            Panel::Plot("push", &["plots/torque/push"]),
            Panel::Plot("QP and saturation", &["plots/safety/flags"]),
        ],
        shares: &[1.0, 1.0, 0.6, 0.6],
    },
    Tab {
        name: "observer",
        panels: &[
            Panel::Plot("disturbance: ESO against truth", &["plots/disturbance/**"]),
            Panel::Plot(
                "state: estimate against truth",
                &[
                    "plots/position/estimate",
                    "plots/position/truth",
                    "plots/tilt/estimate",
                    "plots/tilt/truth",
                ],
            ),
        ],
        shares: &[1.0, 1.0],
    },
    Tab {
        name: "timing and events",
        panels: &[
            Panel::Plot("stage times", &["plots/timing/**"]),
            Panel::Plot("deadline misses", &["plots/deadline_misses/**"]),
            Panel::Events,
        ],
        shares: &[2.0, 1.0, 2.0],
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
fn query(entry: &str) -> String {
    match entry.strip_prefix('-') {
        Some(path) => format!("- /{path}"),
        None => format!("+ /{entry}"),
    }
}

fn view(panel: &Panel) -> ContainerLike {
    match panel {
        Panel::Scene => Spatial3DView::new("ballbot").with_origin(WORLD).into(),
        Panel::Events => TextLogView::new("events").with_origin(EVENTS).into(),
        Panel::Plot(name, contents) => {
            TimeSeriesView::new(*name).with_contents(contents.iter().map(|c| query(c))).into()
        }
    }
}

/// The viewer layout: the [`TABS`], the scene first; the blueprint and selection panels start
/// collapsed to leave the room to the views.
pub fn blueprint() -> Blueprint {
    let tabs = TABS.iter().map(|tab| {
        let views = tab.panels.iter().map(view);
        Vertical::new(views).with_name(tab.name).with_row_shares(tab.shares.to_vec()).into()
    });
    Blueprint::new(Tabs::new(tabs))
        .with_blueprint_panel(BlueprintPanel::from_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::from_state(PanelState::Collapsed))
}
