//! The app's keys, without a window: which key asks for which [`Action`], given what is
//! shown (space plays or pauses as playback stands; the arrows stop at the first and last
//! frame and target). The window turns its key events into [`KeyPress`]es; the help
//! overlay lists [`BINDINGS`], the table this mapping follows.

use super::action::Action;
use super::workbench::Workbench;
use crate::planner::Stage;

/// A key the app answers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Key {
    Space,
    ArrowLeft,
    ArrowRight,
    ArrowUp,
    ArrowDown,
    PageUp,
    PageDown,
    N,
    P,
    F,
    B,
    L,
    S,
    Num1,
    Num2,
    Num3,
    Questionmark,
    Escape,
}

/// A key pressed, with the modifiers held.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct KeyPress {
    pub key: Key,
    /// Ctrl (Cmd on a Mac).
    pub command: bool,
    pub shift: bool,
}

impl KeyPress {
    pub fn plain(key: Key) -> KeyPress {
        KeyPress {
            key,
            command: false,
            shift: false,
        }
    }

    pub fn with_shift(key: Key) -> KeyPress {
        KeyPress {
            shift: true,
            ..KeyPress::plain(key)
        }
    }

    pub fn with_command(key: Key) -> KeyPress {
        KeyPress {
            command: true,
            ..KeyPress::plain(key)
        }
    }
}

/// Every binding as the help overlay lists it: the keys, and what they do.
pub const BINDINGS: [(&str, &str); 12] = [
    ("Space", "play or pause the pick"),
    ("← / →", "previous or next frame of a bag"),
    ("↑ / ↓", "previous or next target"),
    (
        "N / P",
        "next or previous session (Page Down / Page Up too)",
    ),
    ("F", "next failure (sessions and a bag's attempts)"),
    ("Shift+F", "previous failure"),
    ("1 / 2 / 3", "jump to stage 1, 2 or 3"),
    ("L", "label every block, or only the occupied ones"),
    ("B", "A/B: swap which plan is drawn solid"),
    ("Ctrl+S", "save a bug report"),
    ("?", "show or hide this help"),
    ("Esc", "close this help"),
];

/// What `press` asks for, with the workbench as it is now (nothing when it asks for
/// nothing here: the arrows at either end, a key with modifiers it has no binding for).
pub fn actions_for(press: KeyPress, workbench: &Workbench) -> Vec<Action> {
    let view = workbench.view.as_ref();
    let frame = view.map(|v| (v.frame, v.frames.len()));
    let target = view.map(|v| (v.selected_target, v.analysis.targets.len()));
    if press.command {
        return match press.key {
            Key::S => vec![Action::WriteReport],
            _ => Vec::new(),
        };
    }
    let action = match (press.key, press.shift) {
        (Key::F, true) => Some(Action::StepFailure(false)),
        (Key::F, false) => Some(Action::StepFailure(true)),
        // `?` is typed with Shift on most layouts.
        (Key::Questionmark, _) => Some(Action::ToggleHelp),
        (_, true) => None,
        (Key::Space, _) if workbench.playback.playing => Some(Action::Pause),
        (Key::Space, _) => view.map(|_| Action::Play),
        (Key::ArrowLeft, _) => frame
            .filter(|&(at, _)| at > 0)
            .map(|(at, _)| Action::SetFrame(at - 1)),
        (Key::ArrowRight, _) => frame
            .filter(|&(at, total)| at + 1 < total)
            .map(|(at, _)| Action::SetFrame(at + 1)),
        (Key::ArrowUp, _) => target
            .filter(|&(at, _)| at > 0)
            .map(|(at, _)| Action::SelectTarget(at - 1)),
        (Key::ArrowDown, _) => target
            .filter(|&(at, total)| at + 1 < total)
            .map(|(at, _)| Action::SelectTarget(at + 1)),
        (Key::N | Key::PageDown, _) => Some(Action::Next),
        (Key::P | Key::PageUp, _) => Some(Action::Previous),
        (Key::Num1, _) => Some(Action::SeekStage(Stage::Horizontal)),
        (Key::Num2, _) => Some(Action::SeekStage(Stage::Vertical)),
        (Key::Num3, _) => Some(Action::SeekStage(Stage::Drag)),
        (Key::L, _) => Some(Action::ShowAllBlockLabels(!workbench.all_block_labels)),
        (Key::B, _) => Some(Action::SwapAbShown),
        (Key::Escape, _) if workbench.help_shown => Some(Action::ToggleHelp),
        (Key::Escape | Key::S, _) => None,
    };
    action.into_iter().collect()
}
