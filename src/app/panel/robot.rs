//! The robot's planner section (`pushdrag node` on the robot): which node, its parameters
//! beside the panel's (those that differ marked), A/B against them, and "apply to robot",
//! the one button that changes what the robot runs, with the robot's answer.

use super::{CHANGED, ERROR};
use crate::app::ab::Baseline;
use crate::app::action::Action;
use crate::app::robot::RobotTarget;
use crate::app::workbench::Workbench;
use crate::model::PARAM_SPECS;
use rerun::external::egui::{self, RichText};

/// The domain the robot is on: the live source's, else `ROS_DOMAIN_ID`'s (else 0).
fn robot_domain(workbench: &Workbench) -> u16 {
    workbench
        .live
        .as_ref()
        .and_then(|live| live.label.strip_prefix("ros2:"))
        .and_then(|rest| rest.split(' ').next())
        .and_then(|domain| domain.parse().ok())
        .unwrap_or_else(|| crate::live::dds::domain_id(None).unwrap_or(0))
}

pub(super) fn robot_ui(ui: &mut egui::Ui, workbench: &Workbench, actions: &mut Vec<Action>) {
    egui::CollapsingHeader::new(RichText::new("Robot's planner (pushdrag node)").strong())
        .default_open(workbench.robot.is_some())
        .show(ui, |ui| {
            let id = ui.id().with("robot-node");
            let mut node = ui.data_mut(|data| {
                data.get_temp_mut_or_insert_with(id, || "/pushdrag".to_owned())
                    .clone()
            });
            let domain = robot_domain(workbench);
            ui.horizontal(|ui| {
                ui.label("node");
                let edited = ui
                    .add(egui::TextEdit::singleline(&mut node).desired_width(140.0))
                    .on_hover_text("the node's full name, as `ros2 node list` prints it");
                if edited.changed() {
                    ui.data_mut(|data| data.insert_temp(id, node.clone()));
                }
                let busy = workbench
                    .robot
                    .as_ref()
                    .is_some_and(|link| link.busy().is_some());
                if ui
                    .add_enabled(!busy, egui::Button::new("read"))
                    .on_hover_text(format!(
                        "read its parameters (domain {domain}); sends nothing"
                    ))
                    .clicked()
                {
                    actions.push(Action::ConnectRobot(RobotTarget {
                        domain,
                        node: node.clone(),
                    }));
                }
            });
            let Some(link) = &workbench.robot else {
                ui.label(RichText::new("not linked: nothing is read or sent").weak());
                return;
            };
            if let Some(busy) = link.busy() {
                ui.horizontal(|ui| {
                    ui.spinner();
                    ui.label(busy);
                });
            }
            if let Some(error) = &link.error {
                ui.label(RichText::new(error).color(ERROR));
            }
            let (Some(robot), Some(view)) = (&link.params, &workbench.view) else {
                return;
            };
            let differing: Vec<_> = PARAM_SPECS
                .iter()
                .filter(|spec| robot.value(spec.key) != view.params.value(spec.key))
                .collect();
            egui::Grid::new("robot-params")
                .striped(true)
                .show(ui, |ui| {
                    ui.label(RichText::new("parameter").small());
                    ui.label(RichText::new("A robot").small());
                    ui.label(RichText::new("B panel").small());
                    ui.end_row();
                    for spec in PARAM_SPECS {
                        let differs = robot.value(spec.key) != view.params.value(spec.key);
                        let text = |value: String| {
                            let text = RichText::new(value);
                            if differs {
                                text.color(CHANGED).strong()
                            } else {
                                text
                            }
                        };
                        ui.label(text(spec.name().to_owned()));
                        ui.label(text(robot.value(spec.key).to_string()));
                        ui.label(text(view.params.value(spec.key).to_string()));
                        ui.end_row();
                    }
                });
            ui.label(
                RichText::new(format!(
                    "{} of {} parameters differ",
                    differing.len(),
                    PARAM_SPECS.len()
                ))
                .small(),
            );
            ui.horizontal(|ui| {
                let comparing = workbench
                    .ab
                    .as_ref()
                    .is_some_and(|ab| matches!(ab.baseline, Baseline::Robot(_)));
                if ui
                    .selectable_label(comparing, "compare (A/B)")
                    .on_hover_text("plan this frame and the season under the robot's set too")
                    .clicked()
                {
                    actions.push(Action::SetAb(
                        (!comparing).then(|| Baseline::Robot(robot.clone())),
                    ));
                }
                if ui
                    .add_enabled(
                        !differing.is_empty() && link.busy().is_none(),
                        egui::Button::new("apply to robot"),
                    )
                    .on_hover_text("send the panel's parameters (set_parameters_atomically)")
                    .clicked()
                {
                    actions.push(Action::ApplyToRobot);
                }
            });
            if let Some(answer) = &link.answer {
                let text = if answer.successful {
                    RichText::new(format!("the robot took them ({})", link.target.node))
                } else {
                    RichText::new(format!("the robot refused: {}", answer.reason)).color(ERROR)
                };
                ui.label(text);
            }
        });
}
