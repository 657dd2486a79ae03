//! The layout the viewer opens on, built from Rerun's blueprint archetypes rather than re_sdk's `Blueprint`
//! helpers: in re_sdk 0.36 a `Spatial3DView` cannot be given view properties, and the 3D view's eye is one
//! (`{view}/EyeControls3D`, as `re_sdk/src/blueprint/view.rs` logs properties). The messages go to a blueprint
//! stream in memory (on the `blueprint` sequence at 0, as `Blueprint::to_log_msgs` does) and then to the recording
//! with `send_blueprint`, activated as the default.
//!
//! ```text
//! ┌──────────────────────────────┬──────────────────────────┐
//! │                              │ task and plan (markdown) │
//! │  3D scene, eye from above    │                          │
//! │  the person's side of the    │ DFA state  │ accepting   │
//! │  table, looking at its centre│ log | plots (tabs)       │
//! └──────────────────────────────┴──────────────────────────┘
//! ```
//!
//! The blueprint and selection panels start collapsed, and the time panel to its one line, on `sim_time`,
//! following to the end.

use re_sdk::external::re_log_types::BlueprintActivationCommand;
use re_sdk::{RecordingStream, RecordingStreamBuilder, RecordingStreamResult};
use re_sdk_types::blueprint::archetypes::{
    ContainerBlueprint, EyeControls3D, PanelBlueprint, PlotLegend, ScalarAxis, TimePanelBlueprint, ViewBlueprint,
    ViewContents, ViewportBlueprint,
};
use re_sdk_types::blueprint::components::{
    ColumnShare, ContainerKind, Eye3DKind, IncludedContent, PanelState, PlayState, QueryExpression, RootContainer,
    RowShare, TimelineName, ViewClass,
};
use re_sdk_types::components::Name;
use re_sdk_types::datatypes::{Float32, Uuid};

use super::paths;
use crate::scene::Scene;

/// Where the 3D view's camera starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Eye {
    pub position: [f32; 3],
    pub look_target: [f32; 3],
    pub eye_up: [f32; 3],
}

/// A three-quarter view from above the person's side of the table (+x, the far edge from the robot), a little
/// to one side, looking at the table's centre with Z up; far enough that the table, every region and the arm
/// (reaching up to about 0.9 m above the table) are in frame.
pub fn eye(scene: &Scene) -> Eye {
    let t = &scene.table;
    let span = t.size[0].max(t.size[1]);
    let target = [t.centre[0], t.centre[1], t.top_height + 0.1];
    // On the +y side: the scene's side wall stands at -y, so it stays behind the table.
    let position = [t.centre[0] + 1.0 * span, t.centre[1] + 0.6 * span, t.top_height + 0.65 * span];
    Eye { position: position.map(|v| v as f32), look_target: target.map(|v| v as f32), eye_up: [0.0, 0.0, 1.0] }
}

/// A view of the layout: its class, name, origin.
struct View {
    class: &'static str,
    name: &'static str,
    origin: &'static str,
}

/// The blueprint path and id of the `n`-th element of the layout (fixed ids: the layout is always the same).
fn id(kind: &str, n: u8) -> (String, Uuid) {
    let mut bytes = *b"ltl-twin-layout\0";
    bytes[15] = n;
    let hex: String = bytes.iter().map(|b| format!("{b:02x}")).collect();
    let text = format!("{}-{}-{}-{}-{}", &hex[0..8], &hex[8..12], &hex[12..16], &hex[16..20], &hex[20..32]);
    (format!("{kind}/{text}"), Uuid { bytes })
}

fn log_view(stream: &RecordingStream, n: u8, view: &View) -> RecordingStreamResult<String> {
    let (path, _) = id("view", n);
    stream.log(format!("{path}/ViewContents"), &ViewContents::new([QueryExpression("$origin/**".into())]))?;
    stream.log(
        path.as_str(),
        &ViewBlueprint::new(ViewClass(view.class.into()))
            .with_display_name(Name(view.name.into()))
            .with_space_origin(view.origin),
    )?;
    Ok(path)
}

fn log_container(
    stream: &RecordingStream,
    n: u8,
    kind: ContainerKind,
    contents: &[String],
    shares: Option<&[f32]>,
) -> RecordingStreamResult<(String, Uuid)> {
    let (path, uuid) = id("container", n);
    let mut arch =
        ContainerBlueprint::new(kind).with_contents(contents.iter().map(|c| IncludedContent(c.as_str().into())));
    match (kind, shares) {
        (ContainerKind::Horizontal, Some(s)) => arch = arch.with_col_shares(s.iter().map(|&v| ColumnShare(Float32(v)))),
        (ContainerKind::Vertical, Some(s)) => arch = arch.with_row_shares(s.iter().map(|&v| RowShare(Float32(v)))),
        _ => {}
    }
    stream.log(path.as_str(), &arch)?;
    Ok((path, uuid))
}

/// Sends the layout (module docs) to `recording`, as its default blueprint.
pub fn send(recording: &RecordingStream, application_id: &str, scene: &Scene) -> RecordingStreamResult<()> {
    let application_id = re_sdk::ApplicationId::new_or_unknown(application_id);
    let (stream, storage) = RecordingStreamBuilder::new(application_id).blueprint().memory()?;
    stream.set_time_sequence("blueprint", 0);
    let scene_view = log_view(&stream, 0, &View { class: "3D", name: "scene", origin: "/world" })?;
    let e = eye(scene);
    stream.log(
        format!("{scene_view}/EyeControls3D"),
        &EyeControls3D::new()
            .with_kind(Eye3DKind::Orbital)
            .with_position(e.position)
            .with_look_target(e.look_target)
            .with_eye_up(e.eye_up),
    )?;
    let plan = log_view(&stream, 1, &View { class: "TextDocument", name: "task and plan", origin: paths::PLAN })?;
    // The task's progress as two plots, each named for what it shows: the DFA state (0, 1, 2, ...) and whether
    // the DFA accepts (0 or 1, its axis held at -0.1..1.1), which on one axis read as one line at "0".
    let state = View { class: "TimeSeries", name: "task progress: DFA state", origin: paths::DFA_STATE };
    let state = log_view(&stream, 2, &state)?;
    let accepting =
        View { class: "TimeSeries", name: "task progress: accepting (1 = yes)", origin: paths::DFA_ACCEPTING };
    let accepting = log_view(&stream, 12, &accepting)?;
    stream.log(format!("{accepting}/ScalarAxis"), &ScalarAxis::new().with_range([-0.1, 1.1]))?;
    for view in [&state, &accepting] {
        // One series each, named by the view: a legend would only repeat it.
        stream.log(format!("{view}/PlotLegend"), &PlotLegend::new().with_visible(false))?;
    }
    let (progress, _) = log_container(&stream, 13, ContainerKind::Horizontal, &[state, accepting], None)?;
    let plots = [
        ("height error (m)", paths::HEIGHT_ERROR),
        ("smallest clearance (m)", paths::MIN_CLEARANCE),
        ("QP solve (µs)", paths::QP_SOLVER_US),
        ("joint velocities (rad/s)", paths::JOINT_VELOCITY),
    ];
    let mut tabs = Vec::new();
    for (i, (name, origin)) in plots.into_iter().enumerate() {
        tabs.push(log_view(&stream, 3 + i as u8, &View { class: "TimeSeries", name, origin })?);
    }
    let contacts = View { class: "TimeSeries", name: "contacts (mm)", origin: paths::CONTACTS };
    tabs.insert(1, log_view(&stream, 11, &contacts)?);
    tabs.insert(0, log_view(&stream, 7, &View { class: "TextLog", name: "log", origin: paths::LOG })?);
    let (tabs, _) = log_container(&stream, 8, ContainerKind::Tabs, &tabs, None)?;
    let right = [plan, progress, tabs];
    let (right, _) = log_container(&stream, 9, ContainerKind::Vertical, &right, Some(&[4.0, 0.7, 1.0]))?;
    let (_, root) = log_container(&stream, 10, ContainerKind::Horizontal, &[scene_view, right], Some(&[3.0, 2.0]))?;
    stream.log("viewport", &ViewportBlueprint::new().with_root_container(RootContainer(root)))?;
    // The views get the window: the blueprint and selection panels start collapsed, the time panel to its one
    // line (the time and the play controls; its streams list would take a fifth of the height). It follows the
    // recording to its end, where the task's outcome is (scrub back to watch it happen).
    stream.log("blueprint_panel", &PanelBlueprint::new().with_state(PanelState::Collapsed))?;
    stream.log("selection_panel", &PanelBlueprint::new().with_state(PanelState::Collapsed))?;
    stream.log(
        "time_panel",
        &TimePanelBlueprint::new()
            .with_state(PanelState::Collapsed)
            .with_timeline(TimelineName(paths::SIM_TIME.into()))
            .with_play_state(PlayState::Following),
    )?;
    // `take` flushes the stream's batcher before handing the messages over.
    let msgs = storage.take();
    // The sink holds a handle on the stream: without this, the stream's threads would outlive it.
    stream.disconnect();
    let Some(blueprint_id) = msgs.first().map(|m| m.store_id().clone()) else { return Ok(()) };
    let activation = BlueprintActivationCommand { blueprint_id, make_active: true, make_default: true };
    recording.send_blueprint(msgs, activation);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::synthetic;

    #[test]
    fn the_eye_looks_at_the_table_centre_from_above_the_persons_side() {
        let scene = synthetic::scene(4, 12).unwrap();
        let e = eye(&scene);
        let t = &scene.table;
        assert_eq!(e.eye_up, [0.0, 0.0, 1.0]);
        assert!(
            (e.look_target[0] as f64 - t.centre[0]).abs() < 1e-6
                && (e.look_target[1] as f64 - t.centre[1]).abs() < 1e-6
        );
        assert!(e.position[0] as f64 > t.centre[0] + t.size[0] / 2.0, "beyond the person's (+x) edge");
        assert!(e.position[2] as f64 > t.top_height + 0.9, "above the arm");
    }

    #[test]
    fn layout_ids_are_uuids_in_their_text_form() {
        let (path, uuid) = id("view", 7);
        let text = path.strip_prefix("view/").unwrap();
        assert_eq!(text.len(), 36);
        assert_eq!(text.matches('-').count(), 4);
        assert_eq!(uuid.bytes[15], 7);
        assert!(text.ends_with("07"));
    }
}
