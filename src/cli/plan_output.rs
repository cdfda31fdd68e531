//! The `plan` command's output: the JSON of docs/method.md section 10 and a readable summary.

use nalgebra::{Point3, Vector2};
use pushdrag::model::{BlockCounts, BlockName, Layer, Params, Row};
use pushdrag::perception::contacts::Contacts;
use pushdrag::planner::{Group, Plan};
use pushdrag::roi::Roi;
use serde::Serialize;
use std::fmt::Write;

/// Everything the output of one target is made from.
pub struct TargetReport<'a> {
    pub roi: &'a Roi,
    pub counts: &'a BlockCounts,
    pub params: &'a Params,
    pub plan: &'a Plan,
    /// What the gripper touches, when planned on a cloud.
    pub contacts: Option<&'a Contacts>,
}

/// A stage's contacts in the JSON: the points its fingers sweep through, and how many of
/// them a lateral move (a push) or a vertical one (a swallow) reached first.
#[derive(Serialize)]
struct ContactJson {
    points: usize,
    pushed: usize,
    swallowed: usize,
    /// Per straight move of the stage's path, the points it touched first.
    moves: Vec<usize>,
}

fn contact_json(contacts: Option<&Contacts>, stage: usize) -> Option<ContactJson> {
    contacts.map(|c| ContactJson {
        points: c.stages[stage].points.len(),
        pushed: c.stages[stage].pushed,
        swallowed: c.stages[stage].swallowed,
        moves: c.stages[stage].by_move.clone(),
    })
}

#[derive(Serialize)]
struct PlanJson<'a> {
    target: TargetJson,
    params: &'a Params,
    layers: Vec<LayerJson>,
    stages: StagesJson<'a>,
    waypoints: Vec<WaypointJson>,
    /// Obstacle points between the fingers at the closing pose (planned on a cloud).
    #[serde(skip_serializing_if = "Option::is_none")]
    mis_capture: Option<usize>,
}

#[derive(Serialize)]
struct TargetJson {
    center: [f64; 3],
    size: [f64; 3],
}

#[derive(Serialize)]
struct LayerJson {
    layer: u8,
    blocks: Vec<BlockJson>,
}

#[derive(Serialize)]
struct BlockJson {
    name: String,
    count: u32,
    occupied: bool,
    min: [f64; 3],
    max: [f64; 3],
}

#[derive(Serialize)]
struct StagesJson<'a> {
    horizontal: HorizontalJson<'a>,
    vertical: VerticalJson<'a>,
    drag: DragJson<'a>,
}

#[derive(Serialize)]
struct HorizontalJson<'a> {
    strategy: &'static str,
    n_h: usize,
    group: Vec<String>,
    direction: [f64; 2],
    reason: &'a str,
    #[serde(skip_serializing_if = "Option::is_none")]
    contacts: Option<ContactJson>,
}

#[derive(Serialize)]
struct VerticalJson<'a> {
    strategy: &'static str,
    axis: [f64; 2],
    reason: &'a str,
    #[serde(skip_serializing_if = "Option::is_none")]
    contacts: Option<ContactJson>,
}

#[derive(Serialize)]
struct DragJson<'a> {
    strategy: &'static str,
    group: Vec<String>,
    direction: [f64; 2],
    reason: &'a str,
    #[serde(skip_serializing_if = "Option::is_none")]
    contacts: Option<ContactJson>,
}

#[derive(Serialize)]
struct WaypointJson {
    t: f64,
    position: [f64; 3],
    stage: &'static str,
}

fn names(group: &Group) -> Vec<String> {
    group.blocks.iter().map(|b| b.to_string()).collect()
}

fn pair(vector: Vector2<f64>) -> [f64; 2] {
    [vector.x + 0.0, vector.y + 0.0]
}

fn triple(point: Point3<f64>) -> [f64; 3] {
    [point.x + 0.0, point.y + 0.0, point.z + 0.0]
}

impl TargetReport<'_> {
    fn json_value(&self) -> PlanJson<'_> {
        let min_points = self.params.min_points;
        let layers = Layer::ALL
            .into_iter()
            .map(|layer| LayerJson {
                layer: layer.number(),
                blocks: BlockName::ALL
                    .into_iter()
                    .map(|name| {
                        let block = self.roi.block(layer, name);
                        BlockJson {
                            name: name.to_string(),
                            count: self.counts.get(layer, name),
                            occupied: self.counts.is_occupied(layer, name, min_points),
                            min: triple(block.min),
                            max: triple(block.max),
                        }
                    })
                    .collect(),
            })
            .collect();
        let plan = self.plan;
        PlanJson {
            target: TargetJson {
                center: triple(self.roi.target.center),
                size: [
                    self.roi.target.size.x,
                    self.roi.target.size.y,
                    self.roi.target.size.z,
                ],
            },
            params: self.params,
            layers,
            stages: StagesJson {
                horizontal: HorizontalJson {
                    strategy: plan.horizontal.strategy.as_str(),
                    n_h: plan.horizontal.n_h,
                    group: names(&plan.horizontal.group),
                    direction: pair(plan.horizontal.direction),
                    reason: &plan.horizontal.reason,
                    contacts: contact_json(self.contacts, 0),
                },
                vertical: VerticalJson {
                    strategy: plan.vertical.strategy.as_str(),
                    axis: pair(plan.vertical.axis),
                    reason: &plan.vertical.reason,
                    contacts: contact_json(self.contacts, 1),
                },
                drag: DragJson {
                    strategy: plan.drag.strategy.as_str(),
                    group: names(&plan.drag.group),
                    direction: pair(plan.drag.direction),
                    reason: &plan.drag.reason,
                    contacts: contact_json(self.contacts, 2),
                },
            },
            waypoints: plan
                .waypoints
                .iter()
                .map(|waypoint| WaypointJson {
                    t: waypoint.t,
                    position: triple(waypoint.position),
                    stage: waypoint.stage.as_str(),
                })
                .collect(),
            mis_capture: self.contacts.map(|c| c.mis_capture.len()),
        }
    }

    /// The JSON object of one target, with an `id` key first.
    pub fn to_json_value_with_id(&self, id: &str) -> serde_json::Value {
        let mut object = serde_json::Map::new();
        object.insert("id".to_owned(), serde_json::Value::from(id));
        if let Ok(serde_json::Value::Object(fields)) = serde_json::to_value(self.json_value()) {
            object.extend(fields);
        }
        serde_json::Value::Object(object)
    }

    /// The JSON of docs/method.md section 10, pretty-printed, with a final newline.
    pub fn to_json(&self) -> String {
        let mut text = serde_json::to_string_pretty(&self.json_value())
            .unwrap_or_else(|error| format!("{{\"error\": \"{error}\"}}"));
        text.push('\n');
        text
    }

    /// A readable summary: the counts grids, the three stages with reasons, the waypoints.
    pub fn to_text(&self) -> String {
        let mut text = String::new();
        let target = &self.roi.target;
        let mm = pushdrag::model::millimetres;
        let _ = writeln!(
            text,
            "target: centre ({:.1}, {:.1}, {:.1}) mm, size {:.1} x {:.1} x {:.1} mm",
            mm(target.center.x),
            mm(target.center.y),
            mm(target.center.z),
            mm(target.size.x),
            mm(target.size.y),
            mm(target.size.z)
        );
        let _ = writeln!(
            text,
            "block counts (seen from above, rear row on top; * = occupied, >= {} points):",
            self.params.min_points
        );
        let mut header = String::new();
        for layer in Layer::ALL {
            let (low, high) = self.roi.layer_extent(layer);
            let title = format!("layer {} z {:.0}..{:.0}", layer.number(), mm(low), mm(high));
            let _ = write!(header, "  {title:<24}");
        }
        let _ = writeln!(text, "{}", header.trim_end());
        for row in [Row::R, Row::C, Row::F] {
            let mut line = String::new();
            for layer in Layer::ALL {
                let mut cells = String::new();
                for block in BlockName::ALL.into_iter().filter(|b| b.row == row) {
                    let count = self.counts.get(layer, block);
                    let mark = if self
                        .counts
                        .is_occupied(layer, block, self.params.min_points)
                    {
                        '*'
                    } else {
                        ' '
                    };
                    let _ = write!(cells, "{block} {count:>4}{mark} ");
                }
                let _ = write!(line, "  {cells:<24}");
            }
            let _ = writeln!(text, "{}", line.trim_end());
        }
        let plan = self.plan;
        let _ = writeln!(text);
        for summary in plan.stage_summaries() {
            let title = format!(
                "stage {} {}:",
                summary.stage.number(),
                summary.stage.as_str()
            );
            let _ = writeln!(
                text,
                "{title:<19} {}\n  {}",
                summary.strategy, summary.reason
            );
            if let Some(contacts) = self.contacts {
                let stage = &contacts.stages[usize::from(summary.stage.number()) - 1];
                let _ = writeln!(
                    text,
                    "  touches {} obstacle points ({} pushed, {} swallowed; per move {:?})",
                    stage.points.len(),
                    stage.pushed,
                    stage.swallowed,
                    stage.by_move
                );
            }
        }
        if let Some(contacts) = self.contacts {
            let _ = writeln!(
                text,
                "closing pose: {} obstacle points between the fingers (mis-capture risk); \
                 kinematic model: points do not move when touched",
                contacts.mis_capture.len()
            );
        }
        let _ = writeln!(text);
        let _ = writeln!(
            text,
            "waypoints ({}, at {:.0} mm/s):",
            plan.waypoints.len(),
            mm(self.params.speed)
        );
        let _ = writeln!(
            text,
            "  {:>7}  {:>8}  {:>8}  {:>8}  stage",
            "t [s]", "x [mm]", "y [mm]", "z [mm]"
        );
        for waypoint in &plan.waypoints {
            let p = waypoint.position;
            let _ = writeln!(
                text,
                "  {:>7.3}  {:>8.1}  {:>8.1}  {:>8.1}  {}",
                waypoint.t,
                mm(p.x),
                mm(p.y),
                mm(p.z),
                waypoint.stage.as_str()
            );
        }
        text
    }
}
