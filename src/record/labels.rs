//! The labels of the 3D view and the camera view, drawn to be read on the views' dark
//! background: near-white text with a marker in the thing's own colour beside it (a label
//! takes its entity's colour in the viewer, so the text and the marker are two entities).
//!
//! - `targets/{id}/labels/occupied`: every occupied block's `L_F 159`, shown;
//!   `targets/{id}/labels/occupied/markers`: a dot in the block's outline colour under each;
//! - `targets/{id}/labels/free`: the free blocks' labels, hidden unless asked for
//!   ([`log_free_labels_shown`], a static `ShowLabels` the app's toggle sets);
//! - `targets/{id}/labels/fruit`: `target 1`, with a dot in the fruit's colour.
//!
//! In the camera view the same, projected (`camera/image/targets/{id}/labels`), placed off
//! the fruit and the blocks' contents and de-cluttered.

use super::{RecordError, TargetRecord, point};
use crate::model::Params;
use rerun::RecordingStream;

/// The text colour of every label: near-white, legible on the views' dark background and on
/// the label's grey plate.
pub const LABEL_TEXT: [u8; 3] = [240, 240, 240];
/// How large a label's marker is, in UI points (screen size at any zoom).
const MARKER_RADIUS: f32 = 4.5;
/// The text's own point: too small to see, it only anchors the text.
const ANCHOR_RADIUS: f32 = 0.5;
/// The fruit's colour, as its marker shows it.
pub(super) const FRUIT_MARKER: [u8; 3] = [235, 50, 70];

/// The outline colour of an occupied block: from amber at `min_points` to red at 4x it,
/// bright enough to read on the 3D view's dark background.
pub fn occupied_outline(count: u32, min_points: u32) -> [u8; 3] {
    let ratio = (f64::from(count) / f64::from(min_points.max(1))).clamp(1.0, 4.0);
    let shade = (ratio - 1.0) / 3.0;
    let mix = |low: f64, high: f64| (low + (high - low) * shade).round() as u8;
    [mix(255.0, 255.0), mix(200.0, 60.0), mix(60.0, 50.0)]
}

/// The alpha of an occupied block's fill: light, so the fruit, the fingers and the path
/// show through several blocks.
pub const OCCUPIED_FILL_ALPHA: u8 = 28;

fn rgb(colour: [u8; 3]) -> rerun::Color {
    rerun::Color::from_rgb(colour[0], colour[1], colour[2])
}

/// The entity path of a target's labels of `kind` (`occupied`, `free`, `fruit`).
pub fn labels_path(target_id: &str, kind: &str) -> String {
    format!("targets/{target_id}/labels/{kind}")
}

/// A block's label text: its name and count.
pub fn block_label(name: crate::model::BlockName, count: u32) -> String {
    format!("{name} {count}")
}

/// One labelled spot: where, what it says, and its marker's colour.
struct Spot {
    at: [f32; 3],
    text: String,
    marker: [u8; 3],
}

fn text_points(spots: &[Spot]) -> rerun::Points3D {
    rerun::Points3D::new(spots.iter().map(|s| s.at))
        .with_colors([rgb(LABEL_TEXT)])
        .with_radii([rerun::Radius::new_ui_points(ANCHOR_RADIUS)])
        .with_labels(spots.iter().map(|s| s.text.clone()))
}

fn marker_points(spots: &[Spot]) -> rerun::Points3D {
    rerun::Points3D::new(spots.iter().map(|s| s.at))
        .with_colors(spots.iter().map(|s| rgb(s.marker)))
        .with_radii([rerun::Radius::new_ui_points(MARKER_RADIUS)])
        .with_show_labels(false)
}

/// A target's label entities for the 3D view (logged with its blocks).
pub(crate) fn label_entities(
    target: &TargetRecord<'_>,
    params: &Params,
) -> Vec<(String, Vec<rerun::SerializedComponentBatch>)> {
    use rerun::AsComponents;
    let mut occupied = Vec::new();
    let mut free = Vec::new();
    for block in target.roi.blocks() {
        let count = target.counts.get(block.layer, block.name);
        let spot = Spot {
            at: point(block.center()),
            text: block_label(block.name, count),
            marker: occupied_outline(count, params.min_points),
        };
        if count >= params.min_points {
            occupied.push(spot);
        } else {
            free.push(spot);
        }
    }
    // On the fruit's front face, so the marker shows from the camera's side.
    let fruit_box = target.roi.target;
    let front = fruit_box.center - nalgebra::Vector3::new(0.0, fruit_box.size.y / 2.0, 0.0);
    let fruit = [Spot {
        at: point(front),
        text: format!("target {}", target.id),
        marker: FRUIT_MARKER,
    }];
    let occupied_path = labels_path(target.id, "occupied");
    vec![
        (
            occupied_path.clone(),
            text_points(&occupied)
                .with_show_labels(true)
                .as_serialized_batches(),
        ),
        (
            format!("{occupied_path}/markers"),
            marker_points(&occupied).as_serialized_batches(),
        ),
        // No `ShowLabels` here: the static one of `log_free_labels_shown` decides.
        (
            labels_path(target.id, "free"),
            text_points(&free).as_serialized_batches(),
        ),
        (
            labels_path(target.id, "fruit"),
            text_points(&fruit)
                .with_show_labels(true)
                .as_serialized_batches(),
        ),
        (
            format!("{}/marker", labels_path(target.id, "fruit")),
            marker_points(&fruit).as_serialized_batches(),
        ),
    ]
}

/// Shows or hides the free blocks' labels of target `target_id` (static: whatever frame or
/// time is shown, and whenever the blocks are logged again).
pub fn log_free_labels_shown(
    rec: &RecordingStream,
    target_id: &str,
    shown: bool,
) -> Result<(), RecordError> {
    rec.log_static(
        labels_path(target_id, "free"),
        &rerun::Points3D::update_fields().with_show_labels(shown),
    )?;
    Ok(())
}

/// The camera view's labels of a target: the fruit's just above its top (so the berry itself
/// stays visible), then each occupied block's hanging from its bottom face (so what it holds
/// stays visible), the fullest first, near-white
/// with a marker in its outline colour. Blocks one behind the other project close together:
/// a label that would sit on one already placed is left out (its count is in the 3D view and
/// the panel's grid), as are those behind the camera or off the image.
pub(super) fn camera_labels(
    target: &TargetRecord<'_>,
    params: &Params,
    image_size: [f32; 2],
    pixel_of: impl Fn(&nalgebra::Point3<f64>) -> Option<[f32; 2]>,
) -> (rerun::Points2D, rerun::Points2D) {
    // A label's plate covers about a fifth of the image's width and a tenth of its height
    // at the view's usual size.
    let apart = |a: [f32; 2], b: [f32; 2]| {
        (a[0] - b[0]).abs() >= image_size[0] * 0.2 || (a[1] - b[1]).abs() >= image_size[1] * 0.1
    };
    let mut at: Vec<[f32; 2]> = Vec::new();
    let mut texts: Vec<String> = Vec::new();
    let mut markers: Vec<rerun::Color> = Vec::new();
    let mut add = |centre: &nalgebra::Point3<f64>, text: String, marker: [u8; 3]| {
        if let Some(pixel) = pixel_of(centre)
            && at.iter().all(|&placed| apart(placed, pixel))
        {
            at.push(pixel);
            texts.push(text);
            markers.push(rgb(marker));
        }
    };
    // The text hangs below its anchor: the anchor goes a fruit's height above the fruit's top.
    let fruit_box = target.roi.target;
    let above_fruit = fruit_box.center + nalgebra::Vector3::new(0.0, 0.0, fruit_box.size.z * 1.5);
    add(&above_fruit, format!("target {}", target.id), FRUIT_MARKER);
    let mut occupied: Vec<_> = target
        .roi
        .blocks()
        .map(|block| (target.counts.get(block.layer, block.name), block))
        .filter(|(count, _)| *count >= params.min_points)
        .collect();
    occupied.sort_by_key(|(count, _)| std::cmp::Reverse(*count));
    for (count, block) in occupied {
        // The text hangs from the block's bottom face, below what the block holds.
        let centre = block.center();
        add(
            &nalgebra::Point3::new(centre.x, centre.y, block.min.z),
            block_label(block.name, count),
            occupied_outline(count, params.min_points),
        );
    }
    let text = rerun::Points2D::new(at.iter().copied())
        .with_colors([rgb(LABEL_TEXT)])
        .with_radii([rerun::Radius::new_ui_points(ANCHOR_RADIUS)])
        .with_labels(texts)
        .with_show_labels(true)
        .with_draw_order(40.0);
    let marker = rerun::Points2D::new(at)
        .with_colors(markers)
        .with_radii([rerun::Radius::new_ui_points(MARKER_RADIUS)])
        .with_show_labels(false)
        .with_draw_order(39.0);
    (text, marker)
}

#[cfg(test)]
mod tests {
    use super::{LABEL_TEXT, occupied_outline};

    /// Relative luminance (sRGB, as WCAG defines it).
    fn luminance([r, g, b]: [u8; 3]) -> f64 {
        let linear = |c: u8| {
            let c = f64::from(c) / 255.0;
            if c <= 0.04045 {
                c / 12.92
            } else {
                ((c + 0.055) / 1.055).powf(2.4)
            }
        };
        0.2126 * linear(r) + 0.7152 * linear(g) + 0.0722 * linear(b)
    }

    fn contrast(a: [u8; 3], b: [u8; 3]) -> f64 {
        let (la, lb) = (luminance(a), luminance(b));
        (la.max(lb) + 0.05) / (la.min(lb) + 0.05)
    }

    /// The label text reads on the label plate (the viewer's dark grey, about (40, 40, 40)
    /// at its opacity over the dark view) at WCAG's AA contrast for body text and more.
    #[test]
    fn label_text_reads_on_the_dark_plate() {
        assert!(contrast(LABEL_TEXT, [40, 40, 40]) > 7.0);
        assert!(contrast(LABEL_TEXT, [60, 60, 60]) > 4.5);
    }

    /// Every occupied outline stands out from the view's dark background, from the
    /// lightest count to the densest.
    #[test]
    fn occupied_outlines_stand_out_on_the_dark_view() {
        for count in [10, 15, 20, 40, 100, 1000] {
            let outline = occupied_outline(count, 10);
            assert!(
                contrast(outline, [30, 35, 40]) > 3.0,
                "{count}: {outline:?}"
            );
        }
        assert_ne!(occupied_outline(10, 10), occupied_outline(40, 10));
    }
}
