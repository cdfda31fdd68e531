//! The default layout of a recording: the 3D view framed on the first target's fruit, its
//! decision document beside it and the pick timeline below; for a bag, the camera's view and
//! the decisions over time too, on the `ros_time` timeline.

use super::{PICK_TIMELINE, ROS_TIME_TIMELINE, RecordError};
use rerun::RecordingStream;

/// Sends the default layout: a large 3D view looking at `first_target`'s fruit from the
/// front and below (the camera's side), beside that target's decision document, with the
/// timeline on `pick` below.
pub fn send_blueprint(
    rec: &RecordingStream,
    first_target: Option<(&str, nalgebra::Point3<f64>)>,
) -> Result<(), RecordError> {
    send_layout(rec, first_target, None, true)
}

/// What a bag's recording adds to the layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BagLayout {
    /// The camera was placed: its image view goes beside the 3D view.
    pub camera: bool,
    /// The depth image is logged too: its view goes under the camera's.
    pub depth: bool,
    /// Every frame was planned: the first target's series go below, on `ros_time`.
    pub series: bool,
}

/// [`send_blueprint`] for a bag: the camera's view beside the 3D view, the first target's
/// series over time below them, and the time panel on `ros_time`.
pub fn send_bag_blueprint(
    rec: &RecordingStream,
    first_target: Option<(&str, nalgebra::Point3<f64>)>,
    bag: BagLayout,
) -> Result<(), RecordError> {
    send_layout(rec, first_target, Some(bag), true)
}

/// [`send_blueprint`], with the viewer's blueprint and selection panels shown or collapsed
/// (the app collapses them: its own panel sits beside the view).
pub fn send_blueprint_with_panels(
    rec: &RecordingStream,
    first_target: Option<(&str, nalgebra::Point3<f64>)>,
    side_panels: bool,
) -> Result<(), RecordError> {
    send_layout(rec, first_target, None, side_panels)
}

/// The layout with a bag's additions when `bag` is given, the viewer's side panels shown or
/// collapsed.
pub fn send_layout(
    rec: &RecordingStream,
    first_target: Option<(&str, nalgebra::Point3<f64>)>,
    bag: Option<BagLayout>,
    side_panels: bool,
) -> Result<(), RecordError> {
    use rerun::blueprint::{
        Blueprint, BlueprintActivation, BlueprintPanel, ContainerLike, Horizontal, SelectionPanel,
        Spatial2DView, Spatial3DView, TextDocumentView, TimePanel, TimeSeriesView, Vertical,
        components::PanelState,
    };
    // The points the HSI filter dropped are left out of the view (add them back in the
    // viewer's blueprint panel).
    // The depth image has a view of its own (in 3D it would be drawn again as points, over
    // the colour image it would hide it).
    let mut contents: Vec<ContainerLike> = vec![
        Spatial3DView::new("3D")
            .with_origin("/")
            .with_contents(["+ /**", "- /cloud/filtered", "- /camera/image/depth"])
            .into(),
    ];
    if let Some(bag) = bag.filter(|bag| bag.camera) {
        let colour = Spatial2DView::new("camera")
            .with_origin("/camera/image")
            .with_contents(["+ $origin/**", "- $origin/depth"]);
        contents.push(if bag.depth {
            Vertical::new(vec![
                colour.into(),
                Spatial2DView::new("depth")
                    .with_origin("/camera/image")
                    .with_contents(["+ $origin/depth"])
                    .into(),
            ])
            .into()
        } else {
            colour.into()
        });
    }
    if let Some((id, _)) = first_target {
        contents.push(
            TextDocumentView::new(format!("decision {id}"))
                .with_origin(format!("/targets/{id}/decision"))
                .into(),
        );
    }
    let shares = match contents.len() {
        1 => vec![1.0],
        2 => vec![2.6, 1.0],
        _ => vec![2.0, 1.6, 1.0],
    };
    let row = Horizontal::new(contents).with_column_shares(shares);
    let (root, timeline): (ContainerLike, &str) = match (bag, first_target) {
        (Some(bag), Some((id, _))) if bag.series => (
            Vertical::new(vec![
                row.into(),
                TimeSeriesView::new(format!("target {id} over time"))
                    .with_origin(format!("/series/{id}"))
                    .into(),
            ])
            .with_row_shares([3.0, 1.0])
            .into(),
            ROS_TIME_TIMELINE,
        ),
        (Some(bag), _) if bag.series => (row.into(), ROS_TIME_TIMELINE),
        _ => (row.into(), PICK_TIMELINE),
    };
    let mut blueprint =
        Blueprint::new(root).with_time_panel(TimePanel::new().with_timeline(timeline));
    if !side_panels {
        blueprint = blueprint
            .with_blueprint_panel(BlueprintPanel::from_state(PanelState::Collapsed))
            .with_selection_panel(SelectionPanel::from_state(PanelState::Collapsed));
    }
    let activation = BlueprintActivation {
        make_active: true,
        make_default: true,
    };
    // The SDK's blueprint API has no eye position for a 3D view: capture the blueprint's
    // messages, add an EyeControls3D property to the 3D view, and send them on.
    let (capture, storage) = rerun::RecordingStreamBuilder::new("pushdrag").memory()?;
    blueprint.send(&capture, activation)?;
    capture.flush_blocking()?;
    let mut messages: Vec<rerun::log::LogMsg> = storage
        .take()
        .into_iter()
        .filter(|message| {
            message.store_id().is_blueprint()
                && !matches!(message, rerun::log::LogMsg::BlueprintActivationCommand(_))
        })
        .collect();
    let Some(blueprint_id) = messages.first().map(|m| m.store_id().clone()) else {
        return Ok(());
    };
    if let Some((_, center)) = first_target
        && let Some(view_path) = view_path_of_class(&messages, "3D")
    {
        let target = [center.x as f32, center.y as f32, center.z as f32];
        let eye = rerun::external::re_sdk_types::blueprint::archetypes::EyeControls3D::new()
            .with_position([target[0] + 0.07, target[1] - 0.23, target[2] - 0.11])
            .with_look_target([target[0], target[1], target[2] + 0.005])
            .with_eye_up([0.0, 0.0, 1.0]);
        let timepoint = rerun::TimePoint::from([(rerun::Timeline::new_sequence("blueprint"), 0)]);
        let chunk = rerun::log::Chunk::builder(format!("{view_path}/EyeControls3D"))
            .with_archetype(rerun::log::RowId::new(), timepoint, &eye)
            .build()
            .and_then(|chunk| chunk.to_arrow_msg());
        if let Ok(arrow_msg) = chunk {
            messages.push(rerun::log::LogMsg::ArrowMsg(
                blueprint_id.clone(),
                arrow_msg,
            ));
        }
    }
    rec.send_blueprint(
        messages,
        rerun::external::re_log_types::BlueprintActivationCommand {
            blueprint_id,
            make_active: activation.make_active,
            make_default: activation.make_default,
        },
    );
    Ok(())
}

/// The entity path of the blueprint's view of class `class` (`3D`, `TextDocument`, ...).
fn view_path_of_class(messages: &[rerun::log::LogMsg], class: &str) -> Option<String> {
    use rerun::external::re_sdk_types::blueprint::{
        archetypes::ViewBlueprint, components::ViewClass,
    };
    let component = ViewBlueprint::descriptor_class_identifier().component;
    messages.iter().find_map(|message| {
        let rerun::log::LogMsg::ArrowMsg(_, arrow_msg) = message else {
            return None;
        };
        let chunk = rerun::log::Chunk::from_arrow_msg(arrow_msg).ok()?;
        let is_class = chunk
            .iter_component::<ViewClass>(component)
            .any(|batch| batch.iter().any(|view_class| view_class.as_str() == class));
        is_class.then(|| {
            chunk
                .entity_path()
                .to_string()
                .trim_start_matches('/')
                .to_owned()
        })
    })
}
