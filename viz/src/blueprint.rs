//! Writes the viewer layout of [`crate::layout`] as Rerun blueprint entities (the archetypes
//! the viewer reads: viewport, containers, views and their properties), with fixed ids, so
//! that a tab can be made the active one, every plot gets its legend corner and its time axis
//! (with the legend's band, [`crate::legend`]) and the map its top-down eye: settings the SDK's
//! `rerun::blueprint` builder keeps to itself in 0.36.3.

use rerun::blueprint::components::{
    ActiveTab, BackgroundKind, ContainerKind, Corner2D, Eye3DKind, IncludedContent, PanelState,
    PlayState, QueryExpression, RootContainer, RowShare, ViewClass,
};
use rerun::components::{Name, Position3D, Vector3D};
use rerun::datatypes::{Float32, Utf8, Vec3D};
use rerun::external::re_log_types::BlueprintActivationCommand;
use rerun::external::re_sdk_types::blueprint::archetypes::{
    Background, ContainerBlueprint, EyeControls3D, PanelBlueprint, PlotLegend, TimeAxis,
    TimePanelBlueprint, ViewBlueprint, ViewContents, ViewportBlueprint,
};
use rerun::external::re_sdk_types::datatypes::{TimeInt, TimeRange, TimeRangeBoundary};
use rerun::external::uuid::Uuid;
use rerun::{RecordingStream, RecordingStreamBuilder, RecordingStreamResult};

use super::VizError;
use super::layout::{Panel, TABS, query};
use super::legend;
use super::mode::APP_ID;
use super::sink::{EVENTS, WORLD, rerun};

/// The floor the map tab's top-down eye frames: its centre and the half-width to show \[m\].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MapFrame {
    /// Centre of the framed floor `[x, y]` \[m\].
    pub centre: [f64; 2],
    /// Half of the framed width \[m\].
    pub half_width: f64,
}

/// The viewer layout to send or save: which of the [`TABS`] is active, and what the map frames.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Layout {
    /// Index in [`TABS`] of the tab shown first.
    pub active_tab: usize,
    /// The map's frame.
    pub map: MapFrame,
    /// The run's simulated duration \[s\], if known: each plot's time axis then runs from its
    /// legend band before `t = 0` to it ([`legend::time_axis`]).
    pub duration_s: Option<f64>,
}

/// Timeline the time panel shows (the simulated time of [`crate::sink`]).
const TIMELINE: &str = "sim_time";

/// Distance of the map's eye above the floor per metre of framed half-width (a vertical field
/// of view of about 50 degrees needs a bit more than 2).
const EYE_HEIGHT_PER_HALF_WIDTH: f64 = 2.2;

impl Layout {
    /// Sends the layout to `rec` and makes it the active and default one of [`APP_ID`].
    pub fn send(&self, rec: &RecordingStream) -> Result<(), VizError> {
        let (stream, storage) =
            RecordingStreamBuilder::new(APP_ID).blueprint().memory().map_err(rerun)?;
        self.log(&stream).map_err(rerun)?;
        let messages = storage.take();
        let blueprint_id = messages
            .first()
            .map(|m| m.store_id().clone())
            .ok_or_else(|| VizError::Rerun("the blueprint stream wrote nothing".into()))?;
        let activation =
            BlueprintActivationCommand { blueprint_id, make_active: true, make_default: true };
        rec.send_blueprint(messages, activation);
        Ok(())
    }

    /// Logs the blueprint entities: a tab container per [`TABS`] entry (rows of views), the
    /// root tabs with the active one, the viewport, and the panels (blueprint and selection
    /// collapsed; the time panel collapsed on [`TIMELINE`], following the newest data).
    fn log(&self, bp: &RecordingStream) -> RecordingStreamResult<()> {
        bp.set_time_sequence("blueprint", 0);
        let mut ids = Ids::default();
        let mut tabs = Vec::new();
        for tab in &TABS {
            let mut rows = Vec::new();
            for row in tab.rows {
                let views: Vec<String> = (row.iter())
                    .map(|p| self.log_view(bp, &mut ids, p, row.len()))
                    .collect::<Result<_, _>>()?;
                rows.push(match views {
                    mut one if one.len() == 1 => one.remove(0),
                    views => {
                        let across = ContainerBlueprint::new(ContainerKind::Horizontal);
                        log_container(bp, &mut ids, across, &views)?.1
                    }
                });
            }
            let tab_container = ContainerBlueprint::new(ContainerKind::Vertical)
                .with_display_name(Name(tab.name.into()))
                .with_row_shares(tab.shares.iter().map(|&s| RowShare(Float32(s))));
            tabs.push(log_container(bp, &mut ids, tab_container, &rows)?.1);
        }
        let root = ContainerBlueprint::new(ContainerKind::Tabs)
            .with_active_tab(ActiveTab(tabs[self.active_tab].as_str().into()));
        let (root, _) = log_container(bp, &mut ids, root, &tabs)?;
        bp.log(
            "viewport",
            &ViewportBlueprint::new().with_root_container(RootContainer(root.into())),
        )?;
        bp.log("blueprint_panel", &PanelBlueprint::new().with_state(PanelState::Collapsed))?;
        bp.log("selection_panel", &PanelBlueprint::new().with_state(PanelState::Collapsed))?;
        bp.log(
            "time_panel",
            &TimePanelBlueprint::new()
                .with_state(PanelState::Collapsed)
                .with_timeline(rerun::blueprint::components::TimelineName(Utf8(TIMELINE.into())))
                .with_play_state(PlayState::Following),
        )
    }

    /// Logs one view (one of `views_in_row` side by side) with its contents and properties;
    /// returns its blueprint path.
    fn log_view(
        &self,
        bp: &RecordingStream,
        ids: &mut Ids,
        panel: &Panel,
        views_in_row: usize,
    ) -> RecordingStreamResult<String> {
        let path = ids.view();
        let (class, name, origin, contents) = match panel {
            Panel::Scene => ("3D", "ballbot", WORLD, vec![format!("+ /{WORLD}/**")]),
            Panel::Map => {
                ("3D", "map (top down, x right, y up)", WORLD, vec![format!("+ /{WORLD}/**")])
            }
            Panel::Events => ("TextLog", "events", EVENTS, vec![format!("+ /{EVENTS}/**")]),
            Panel::Plot(name, entries) => {
                ("TimeSeries", *name, "/", entries.iter().map(|e| query(e)).collect())
            }
        };
        bp.log(
            format!("{path}/ViewContents"),
            &ViewContents::new(contents.into_iter().map(|q| QueryExpression(q.into()))),
        )?;
        bp.log(
            path.as_str(),
            &ViewBlueprint::new(ViewClass(class.into()))
                .with_display_name(Name(name.into()))
                .with_space_origin(origin),
        )?;
        match panel {
            Panel::Plot(_, entries) => {
                bp.log(
                    format!("{path}/PlotLegend"),
                    &PlotLegend::new().with_corner(Corner2D::LeftTop),
                )?;
                if let Some(duration) = self.duration_s {
                    let range = legend::time_axis(entries, views_in_row, duration);
                    bp.log(format!("{path}/TimeAxis"), &time_axis(range))?;
                }
            }
            Panel::Map => {
                bp.log(format!("{path}/EyeControls3D"), &self.top_down_eye())?;
                bp.log(format!("{path}/Background"), &plain_background())?;
            }
            Panel::Scene => bp.log(format!("{path}/Background"), &plain_background())?,
            Panel::Events => {}
        }
        Ok(path)
    }

    /// The map's eye: straight above the framed centre, looking down, `y` up on the screen.
    fn top_down_eye(&self) -> EyeControls3D {
        let [x, y] = self.map.centre.map(|v| v as f32);
        let height = (EYE_HEIGHT_PER_HALF_WIDTH * self.map.half_width) as f32;
        EyeControls3D::new()
            .with_kind(Eye3DKind::Orbital)
            .with_position(Position3D::new(x, y, height))
            .with_look_target(Position3D::new(x, y, 0.0))
            .with_eye_up(Vector3D(Vec3D([0.0, 1.0, 0.0])))
    }
}

/// A plot's time axis over `[start, end]` \[s\] of [`TIMELINE`].
fn time_axis([start, end]: [f64; 2]) -> TimeAxis {
    let at = |t: f64| TimeRangeBoundary::Absolute(TimeInt((t * 1e9).round() as i64));
    TimeAxis::new().with_view_range(TimeRange { start: at(start), end: at(end) })
}

/// A plain dark background for the 3D views (the default gradient hides the thin RRT* edges
/// and bloats screenshots).
fn plain_background() -> Background {
    Background::new(BackgroundKind::SolidColor).with_color(rerun::Color::from_rgb(24, 26, 30))
}

/// Logs `container` holding `children` under the next id; returns the id and its path.
fn log_container(
    bp: &RecordingStream,
    ids: &mut Ids,
    container: ContainerBlueprint,
    children: &[String],
) -> RecordingStreamResult<(Uuid, String)> {
    let id = ids.uuid();
    let path = format!("container/{id}");
    let contents = children.iter().map(|c| IncludedContent(c.as_str().into()));
    bp.log(path.as_str(), &container.with_contents(contents))?;
    Ok((id, path))
}

/// Fixed ids for the blueprint's containers and views, numbered in logging order (the viewer
/// needs UUIDs; fixed ones make the layout the same in every file).
#[derive(Default)]
struct Ids(u128);

impl Ids {
    /// The next id.
    fn uuid(&mut self) -> Uuid {
        self.0 += 1;
        Uuid::from_u128(0xba11_b070_0000_4000_8000_0000_0000_0000 | self.0)
    }

    /// The next view's blueprint path.
    fn view(&mut self) -> String {
        format!("view/{}", self.uuid())
    }
}
