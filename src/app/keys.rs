//! Every key the planner answers to, in one table: the window's handler reads it and Help > Shortcuts lists
//! it, so the list cannot leave a key out. The mouse's gestures are listed beside them.

use eframe::egui::{self, Key, KeyboardShortcut, Modifiers};

use super::tools::Tool;

/// What a key does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    Undo,
    Redo,
    SavePlan,
    OpenPlan,
    Screenshot,
    DeleteSelected,
    CancelDrag,
    PickTool(Tool),
}

impl Action {
    pub fn describe(self) -> String {
        match self {
            Action::Undo => "Undo the last change of the plan".into(),
            Action::Redo => "Redo".into(),
            Action::SavePlan => "Save the plan".into(),
            Action::OpenPlan => "Open a plan".into(),
            Action::Screenshot => "Write a picture of the viewport (PNG)".into(),
            Action::DeleteSelected => "Delete the selected incision".into(),
            Action::CancelDrag => "Cancel the cut or handle being dragged".into(),
            Action::PickTool(t) => format!("Mouse tool: {}", t.label()),
        }
    }

    /// Whether the key acts while a text field has the keyboard. Undo, redo and Delete there are the
    /// field's own (its text); the others mean nothing to a field.
    fn while_typing(self) -> bool {
        matches!(self, Action::SavePlan | Action::OpenPlan | Action::Screenshot | Action::CancelDrag)
    }

    /// Whether the key is taken from egui (a modifier combination nothing else wants) or only looked at
    /// (a plain key: Escape still leaves a field, a digit still types one).
    fn consumed(self) -> bool {
        !matches!(self, Action::DeleteSelected | Action::CancelDrag | Action::PickTool(_))
    }
}

/// One key and what it does.
#[derive(Debug, Clone, Copy)]
pub struct Binding {
    pub shortcut: KeyboardShortcut,
    pub action: Action,
}

const fn bind(modifiers: Modifiers, key: Key, action: Action) -> Binding {
    Binding { shortcut: KeyboardShortcut::new(modifiers, key), action }
}

/// Every binding. Ctrl+Shift+Z comes before Ctrl+Z, which would otherwise match it too.
pub const BINDINGS: [Binding; 14] = [
    bind(Modifiers::COMMAND.plus(Modifiers::SHIFT), Key::Z, Action::Redo),
    bind(Modifiers::COMMAND, Key::Y, Action::Redo),
    bind(Modifiers::COMMAND, Key::Z, Action::Undo),
    bind(Modifiers::COMMAND, Key::S, Action::SavePlan),
    bind(Modifiers::COMMAND, Key::O, Action::OpenPlan),
    bind(Modifiers::NONE, Key::F12, Action::Screenshot),
    bind(Modifiers::COMMAND, Key::P, Action::Screenshot),
    bind(Modifiers::NONE, Key::Delete, Action::DeleteSelected),
    bind(Modifiers::NONE, Key::Escape, Action::CancelDrag),
    bind(Modifiers::NONE, Key::Num1, Action::PickTool(Tool::Select)),
    bind(Modifiers::NONE, Key::Num2, Action::PickTool(Tool::Radial)),
    bind(Modifiers::NONE, Key::Num3, Action::PickTool(Tool::Arcuate)),
    bind(Modifiers::NONE, Key::Num4, Action::PickTool(Tool::Straight)),
    bind(Modifiers::NONE, Key::Num5, Action::PickTool(Tool::Polyline)),
];

/// The mouse's gestures in the viewport, for the same list.
pub const MOUSE: [(&str, &str); 6] = [
    ("Left drag (Radial, Arcuate, Straight, Polyline)", "Draw a cut with the tool in hand"),
    ("Left click (Select)", "Select the incision under the pointer"),
    ("Left drag on a handle (Select)", "Move or resize the selected incision"),
    ("Left drag elsewhere (Select)", "Orbit the camera"),
    ("Right or middle drag", "Orbit the camera"),
    ("Wheel", "Zoom"),
];

/// The actions whose keys were pressed this frame, in table order. `typing`: a text field has the keyboard.
pub fn pressed(ctx: &egui::Context, typing: bool) -> Vec<Action> {
    ctx.input_mut(|i| {
        BINDINGS
            .iter()
            .filter(|b| !typing || b.action.while_typing())
            .filter(|b| {
                if b.action.consumed() {
                    i.consume_shortcut(&b.shortcut)
                } else {
                    i.key_pressed(b.shortcut.logical_key)
                }
            })
            .map(|b| b.action)
            .collect()
    })
}

/// How a binding reads in the list ("Ctrl+Shift+Z").
pub fn key_text(ctx: &egui::Context, b: &Binding) -> String {
    ctx.format_shortcut(&b.shortcut)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_tool_has_the_key_its_button_names() {
        for t in Tool::ALL {
            let b = BINDINGS.iter().find(|b| b.action == Action::PickTool(t)).expect("bound");
            assert_eq!(b.shortcut.logical_key, t.key(), "{t:?}");
        }
    }
}
