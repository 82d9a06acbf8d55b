//! The Rerun viewer layout (blueprint) of an ipm recording: one tab per unit, so opening a
//! `.rrd` (or streaming to a viewer) shows each run's pendulum, events and plots side by
//! side instead of Rerun's guess from the entity tree.
//!
//! A tab holds, left, the 3D scene (`/world/<run>/<unit>`: the body as its model is, or the
//! walking robot), the events
//! (`/events/<run>/<unit>`) and the parameters (`/params/<run>/<unit>`); right, one time series
//! view per signal group (`/plots/<run>/<unit>/<group>`), the groups in stream order. The
//! entity paths are those [`crate::rrd`] writes. A walking robot's 3D view looks from the frame
//! that follows it (its COM over the ground), so the robot stays in view as it walks.

use re_sdk::blueprint::{
    Blueprint, BlueprintPanel, ContainerLike, Horizontal, SelectionPanel, Spatial3DView, Tabs,
    TextDocumentView, TextLogView, TimePanel, TimeSeriesView, Vertical,
};
use re_sdk_types::blueprint::components::PanelState;

use crate::scene3d;
use ipm::engine::urdf::ROBOT_NAME;

/// Units beyond which the layout is Rerun's own (views chosen from the entity tree): the
/// viewer slows down with thousands of views (a study's whole grid).
pub const MAX_UNIT_TABS: usize = 64;

/// Plots of one tab stacked in a column; beyond this many they are tabs of their own.
const MAX_STACKED_PLOTS: usize = 6;

/// What one unit's tab shows.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UnitView {
    /// Run id.
    pub run: String,
    /// Unit name.
    pub unit: String,
    /// Signal groups, in stream order (`com`, `applied`, `main`, ...).
    pub groups: Vec<String>,
    /// Whether the unit has a 3D pendulum (it streams `com.x` and `com.z`).
    pub world: bool,
    /// For a walking robot, the frame its camera follows ([`ipm::telemetry::scene::follow_frame`]).
    pub follow: Option<String>,
}

impl UnitView {
    /// The unit's tab; `urdf`: its 3D view shows the robot's URDF too (the recording's first
    /// robot, whose link frames pose it).
    fn tab(&self, with_run: bool, urdf: bool) -> ContainerLike {
        let base = |root: &str| format!("/{root}/{}/{}", self.run, self.unit);
        let mut left: Vec<ContainerLike> = Vec::new();
        if self.world {
            let view = match &self.follow {
                // The view looks from the frame that follows the robot, so the world moves past
                // it; it shows the unit's scene and the robot's URDF geometry, which `ipm view`
                // loads with Rerun's URDF loader.
                Some(frame) => Spatial3DView::new("scene")
                    .with_origin(scene3d::frame_entity(&base("world"), frame))
                    .with_contents(
                        std::iter::once(format!("{}/**", base("world")))
                            .chain(urdf.then(|| format!("/{ROBOT_NAME}/visual_geometries/**"))),
                    ),
                None => Spatial3DView::new("scene").with_origin(base("world")),
            };
            left.push(view.into());
        }
        left.push(
            TextLogView::new("events")
                .with_origin(base("events"))
                .into(),
        );
        left.push(
            TextDocumentView::new("parameters")
                .with_origin(base("params"))
                .into(),
        );
        let plots: Vec<ContainerLike> = self
            .groups
            .iter()
            .map(|g| {
                TimeSeriesView::new(g.as_str())
                    .with_origin(format!("{}/{g}", base("plots")))
                    .into()
            })
            .collect();
        let name = if with_run {
            format!("{}/{}", self.run, self.unit)
        } else {
            self.unit.clone()
        };
        // The 3D scene is what a person watches first: the larger part of the left column.
        let shares: Vec<f32> = left
            .iter()
            .enumerate()
            .map(|(i, _)| if i == 0 && self.world { 3.0 } else { 1.0 })
            .collect();
        // Up to six plots stack; more (the walking engine has a dozen groups) become tabs, each
        // plot tall enough to read.
        let plots: ContainerLike = if plots.len() > MAX_STACKED_PLOTS {
            Tabs::new(plots).into()
        } else {
            Vertical::new(plots).into()
        };
        Horizontal::new([Vertical::new(left).with_row_shares(shares).into(), plots])
            .with_column_shares([1.2, 1.0])
            .with_name(name)
            .into()
    }
}

/// The layout of a recording holding `units`: a tab per unit, named by the unit (by run/unit
/// when the recording holds several runs); Rerun's automatic layout for more than
/// [`MAX_UNIT_TABS`] units.
pub fn recording_layout(units: &[UnitView]) -> Blueprint {
    if units.len() > MAX_UNIT_TABS {
        return Blueprint::auto();
    }
    let several_runs = units.iter().any(|u| u.run != units[0].run);
    let first_robot = units.iter().position(|u| u.follow.is_some());
    let tabs: Vec<ContainerLike> = units
        .iter()
        .enumerate()
        .map(|(i, u)| u.tab(several_runs, Some(i) == first_robot))
        .collect();
    // The views fill the window: the blueprint tree and the selection start collapsed, the
    // time panel on the simulation clock.
    Blueprint::new(Tabs::new(tabs))
        .with_auto_views(false)
        .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
        .with_time_panel(
            TimePanel::new()
                .with_state(PanelState::Collapsed)
                .with_timeline(crate::ids::TIMELINE),
        )
}
