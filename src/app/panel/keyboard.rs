//! The window's keys: egui's key events turned into [`KeyPress`]es (and taken out of the
//! input, so the embedded viewer does not answer them too), their actions asked of
//! [`keys`], and the help overlay that lists them.

use crate::app::action::Action;
use crate::app::keys::{self, BINDINGS, Key, KeyPress};
use crate::app::workbench::Workbench;
use rerun::external::egui::{self, RichText};

fn key_of(key: egui::Key) -> Option<Key> {
    Some(match key {
        egui::Key::Space => Key::Space,
        egui::Key::ArrowLeft => Key::ArrowLeft,
        egui::Key::ArrowRight => Key::ArrowRight,
        egui::Key::ArrowUp => Key::ArrowUp,
        egui::Key::ArrowDown => Key::ArrowDown,
        egui::Key::PageUp => Key::PageUp,
        egui::Key::PageDown => Key::PageDown,
        egui::Key::N => Key::N,
        egui::Key::P => Key::P,
        egui::Key::F => Key::F,
        egui::Key::B => Key::B,
        egui::Key::L => Key::L,
        egui::Key::S => Key::S,
        egui::Key::Num1 => Key::Num1,
        egui::Key::Num2 => Key::Num2,
        egui::Key::Num3 => Key::Num3,
        egui::Key::Questionmark => Key::Questionmark,
        egui::Key::Escape => Key::Escape,
        _ => return None,
    })
}

/// The actions the keys pressed in `raw_input` ask for, those keys' events taken out of it:
/// run on the raw input before the frame begins, as the embedded viewer takes space and the
/// arrows for its timeline when the frame begins. A key that asks for nothing here is left
/// to the viewer (the arrows step its timeline on a one-frame input). Nothing is taken while
/// a text field has the keyboard.
pub(crate) fn take_key_actions(
    ctx: &egui::Context,
    raw_input: &mut egui::RawInput,
    workbench: &Workbench,
) -> Vec<Action> {
    if ctx.egui_wants_keyboard_input() {
        return Vec::new();
    }
    let mut actions = Vec::new();
    raw_input.events.retain(|event| {
        let egui::Event::Key {
            key,
            pressed,
            modifiers,
            ..
        } = event
        else {
            return true;
        };
        let Some(ours) = key_of(*key) else {
            return true;
        };
        let press = KeyPress {
            key: ours,
            command: modifiers.command,
            shift: modifiers.shift,
        };
        let asked = keys::actions_for(press, workbench);
        if asked.is_empty() {
            return true;
        }
        if *pressed {
            actions.extend(asked);
        }
        // Its release goes too: the viewer never sees the key.
        false
    });
    actions
}

/// The help overlay, when shown: every binding of [`BINDINGS`].
pub(super) fn help_ui(ctx: &egui::Context, workbench: &Workbench, actions: &mut Vec<Action>) {
    if !workbench.help_shown {
        return;
    }
    let mut open = true;
    egui::Window::new("Keys")
        .collapsible(false)
        .resizable(false)
        .anchor(egui::Align2::CENTER_CENTER, egui::vec2(0.0, 0.0))
        .open(&mut open)
        .show(ctx, |ui| {
            egui::Grid::new("keys-help")
                .num_columns(2)
                .spacing([16.0, 6.0])
                .show(ui, |ui| {
                    for (keys, what) in BINDINGS {
                        ui.label(RichText::new(keys).monospace().strong());
                        ui.label(what);
                        ui.end_row();
                    }
                });
            ui.add_space(6.0);
            ui.label(RichText::new("Keys go to a text field while it is being typed in.").weak());
        });
    if !open {
        actions.push(Action::ToggleHelp);
    }
}
