//! The study's figures as a Rerun recording (`figures.rrd` beside them): every recovery map,
//! decision map and the summary chart as an image, laid out as tabs of 2D views (maps, decision
//! maps, summary), so `ipm view out/study/figures.rrd` shows the whole study at a glance.

use std::path::{Path, PathBuf};

use re_sdk::blueprint::{
    Blueprint, BlueprintActivation, BlueprintPanel, ContainerLike, Grid, SelectionPanel,
    Spatial2DView, Tabs, TimePanel,
};
use re_sdk::RecordingStreamBuilder;
use re_sdk_types::archetypes::EncodedImage;
use re_sdk_types::blueprint::components::PanelState;

use ipm::telemetry::TelemetryError;

use crate::ids::APPLICATION_ID;

/// The tab a figure goes to, by its file stem, or `None` for files that are not figures.
fn tab_of(stem: &str) -> Option<&'static str> {
    if stem.starts_with("map_") {
        Some("maps")
    } else if stem.starts_with("decision_") {
        Some("decision maps")
    } else if stem == "summary" {
        Some("summary")
    } else {
        None
    }
}

/// Writes `out` (replacing an old one) with the PNG figures among `files` (a study's files as
/// written, so figures of an earlier study in the same folder are not picked up). Returns the
/// path, or `None` when there is no figure.
pub fn write_figures(out: &Path, files: &[PathBuf]) -> Result<Option<PathBuf>, TelemetryError> {
    let err = |message: String| TelemetryError::Rerun {
        path: out.to_path_buf(),
        message,
    };
    let mut figures: Vec<(&'static str, String, &Path)> = files
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "png"))
        .filter_map(|f| {
            let stem = f.file_stem()?.to_str()?.to_string();
            Some((tab_of(&stem)?, stem, f.as_path()))
        })
        .collect();
    if figures.is_empty() {
        return Ok(None);
    }
    figures.sort_by(|a, b| (a.0, &a.1).cmp(&(b.0, &b.1)));
    match std::fs::remove_file(out) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(err(format!("cannot replace it: {e}"))),
    }
    let rec = RecordingStreamBuilder::new(APPLICATION_ID)
        .recording_id("study-figures")
        .save(out)
        .map_err(|e| err(e.to_string()))?;
    for (_, stem, path) in &figures {
        let image =
            EncodedImage::from_file(path).map_err(|e| err(format!("{}: {e}", path.display())))?;
        rec.log_static(format!("figures/{stem}"), &image)
            .map_err(|e| err(e.to_string()))?;
    }
    let tabs: Vec<ContainerLike> = ["maps", "decision maps", "summary"]
        .into_iter()
        .filter_map(|tab| {
            let views: Vec<ContainerLike> = figures
                .iter()
                .filter(|f| f.0 == tab)
                .map(|(_, stem, _)| {
                    Spatial2DView::new(stem.trim_start_matches("map_").replace('_', " "))
                        .with_origin(format!("/figures/{stem}"))
                        .into()
                })
                .collect();
            (!views.is_empty()).then(|| Grid::new(views).with_name(tab).into())
        })
        .collect();
    Blueprint::new(Tabs::new(tabs))
        .with_auto_views(false)
        .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
        .with_time_panel(TimePanel::new().with_state(PanelState::Hidden))
        .send(&rec, BlueprintActivation::default())
        .map_err(|e| err(format!("sending the layout: {e}")))?;
    rec.flush_blocking().map_err(|e| err(e.to_string()))?;
    drop(rec);
    Ok(Some(out.to_path_buf()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn figures_go_to_their_tabs_and_nothing_else_is_taken() {
        assert_eq!(tab_of("map_lipm_ankle"), Some("maps"));
        assert_eq!(tab_of("decision_ip"), Some("decision maps"));
        assert_eq!(tab_of("summary"), Some("summary"));
        assert_eq!(tab_of("runs"), None);
        let dir = tempfile::tempdir().expect("temp dir");
        let out = dir.path().join("figures.rrd");
        let csv = dir.path().join("runs.csv");
        assert!(write_figures(&out, &[csv])
            .expect("no figure is fine")
            .is_none());
        assert!(!out.exists());
    }
}
