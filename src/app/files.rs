//! Files and prompts: plan and patient files through the file dialog or a typed path, the unsaved-changes
//! question before anything replaces a plan or closes the window, and the crashed-session banner.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, TryRecvError};

use eframe::egui::{self, Color32, RichText};
use raw_window_handle::{
    DisplayHandle, HandleError, HasDisplayHandle, HasWindowHandle, RawWindowHandle, WindowHandle, XlibWindowHandle,
};

use super::panels::Request;
use super::state::PlanId;
use super::{PlannerApp, document};

/// An action waiting for the user's answer to "discard unsaved changes?".
#[derive(Debug, Clone)]
pub(super) enum Pending {
    Close,
    NewPlan(PlanId),
    OpenPlan(PlanId, Box<document::PlanDocument>),
}

fn is_plan_file(p: &Path) -> bool {
    std::fs::read_to_string(p).is_ok_and(|t| t.contains("\"incisions\""))
}

/// What a file dialog's answer is for.
#[derive(Debug, Clone)]
pub(super) enum Choice {
    OpenPlan(PlanId),
    SavePlan(PlanId),
    LoadPatient,
    LoadTopography,
    SaveReport,
    /// The unsaved-changes prompt's Save: plan k, then the plans in `rest`, then `then`.
    SaveBefore {
        k: PlanId,
        rest: Vec<PlanId>,
        then: Pending,
    },
}

/// A file dialog open on a thread of its own: the window goes on drawing (and answering the desktop's
/// "is it responding?") while the user chooses, and results that arrive meanwhile are shown.
pub(super) struct Chooser {
    choice: Choice,
    title: String,
    save: bool,
    answer: Receiver<Option<PathBuf>>,
}

impl Chooser {
    /// The dialog's title, for the window's status line.
    pub(super) fn title(&self) -> &str {
        &self.title
    }
}

/// The window a file dialog belongs to, by its X11 window id: the desktop portal then opens the dialog
/// as the window's child (above it, and modal where the desktop makes portal dialogs modal). The id is a
/// number, so it crosses to the dialog's thread, where the window's own handle (borrowed from the UI
/// thread's frame) cannot go. A Wayland window is named to the portal only through a handle exported
/// on the window's own connection; there the dialog opens on its own, as before.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ParentWindow {
    xid: std::os::raw::c_ulong,
}

impl ParentWindow {
    /// The X11 window behind `window`, if it is one (Xlib or XCB).
    pub fn of(window: &impl HasWindowHandle) -> Option<Self> {
        match window.window_handle().ok()?.as_raw() {
            RawWindowHandle::Xlib(h) => Some(Self { xid: h.window }),
            RawWindowHandle::Xcb(h) => Some(Self { xid: h.window.get().into() }),
            _ => None,
        }
    }
}

impl std::fmt::Display for ParentWindow {
    /// The id as X11 tools print it.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:#x}", self.xid)
    }
}

impl HasWindowHandle for ParentWindow {
    fn window_handle(&self) -> Result<WindowHandle<'_>, HandleError> {
        let raw = RawWindowHandle::Xlib(XlibWindowHandle::new(self.xid));
        // SAFETY: an Xlib handle is the window's id and nothing else: no pointer that could dangle. Should
        // the window close while its dialog is open, the portal is given an id that names no window and
        // opens the dialog on its own.
        Ok(unsafe { WindowHandle::borrow_raw(raw) })
    }
}

impl HasDisplayHandle for ParentWindow {
    /// None: the portal names an X11 parent by its id alone.
    fn display_handle(&self) -> Result<DisplayHandle<'_>, HandleError> {
        Err(HandleError::Unavailable)
    }
}

/// A native file dialog (xdg-desktop-portal), the child of `parent`; None if cancelled or no portal is
/// running.
pub(super) fn native_dialog(
    title: &str,
    extensions: &[&str],
    save: bool,
    parent: Option<ParentWindow>,
) -> Option<PathBuf> {
    let mut dialog = rfd::FileDialog::new().set_title(title).add_filter(extensions.join(", "), extensions);
    if let Some(parent) = &parent {
        dialog = dialog.set_parent(parent);
    }
    if save { dialog.save_file() } else { dialog.pick_file() }
}

impl PlannerApp {
    pub(super) fn handle_request(&mut self, r: Request) {
        let k = self.planner.active;
        match r {
            Request::NewPlan => self.guard(Pending::NewPlan(k)),
            Request::OpenPlan => self.choose(Choice::OpenPlan(k), "Open plan"),
            Request::SavePlan => {
                if self.planner.slots[k].doc.path.is_some() {
                    self.planner.save_plan(k, None);
                } else {
                    self.choose(Choice::SavePlan(k), "Save plan");
                }
            }
            Request::SavePlanAs => self.choose(Choice::SavePlan(k), "Save plan as"),
            Request::LoadPatient => self.choose(Choice::LoadPatient, "Load patient"),
            Request::LoadTopography => self.choose(Choice::LoadTopography, "Load topography"),
            Request::SolveFor(i) => self.solve_for.open_for(&self.planner, k, i),
            Request::Report => self.choose(Choice::SaveReport, "Save report"),
            Request::SaveTypedPath(text) => {
                self.planner.save_plan(k, Some(PathBuf::from(text)));
            }
            Request::LoadTypedPath(text) => {
                let p = PathBuf::from(text);
                if p.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv")) {
                    self.load_topography(p);
                } else if is_plan_file(&p) {
                    self.open_plan(k, &p);
                } else {
                    self.load_patient(p);
                }
            }
        }
    }

    /// Open a file dialog for `choice` on a thread of its own, the window's child where the window is an
    /// X11 one; `take_choice` acts on its answer. One at a time: the window goes on taking clicks while
    /// the dialog is open (a child dialog is modal only where the desktop makes it so), and a second
    /// dialog could otherwise open.
    pub(super) fn choose(&mut self, choice: Choice, title: &str) {
        if let Some(open) = &self.chooser {
            let open = open.title.clone();
            self.planner.info(format!("{title}: the file dialog \"{open}\" is still open; answer it first."));
            return;
        }
        let (extensions, save): (&'static [&'static str], bool) = match &choice {
            Choice::OpenPlan(_) | Choice::LoadPatient => (&["json"], false),
            Choice::SavePlan(_) | Choice::SaveBefore { .. } => (&["json"], true),
            Choice::LoadTopography => (&["csv"], false),
            Choice::SaveReport => (&["html"], true),
        };
        let (send, answer) = std::sync::mpsc::channel();
        let (thread_title, ctx, dialog, parent) =
            (title.to_string(), self.repaint.clone(), Arc::clone(&self.options.file_dialog), self.parent_window);
        let spawned = std::thread::Builder::new().name("file dialog".into()).spawn(move || {
            // Nobody is waiting if the window closed meanwhile: then there is nothing to do.
            let _ = send.send(dialog(&thread_title, extensions, save, parent));
            ctx.request_repaint();
        });
        match spawned {
            Ok(_) => self.chooser = Some(Chooser { choice, title: title.into(), save, answer }),
            Err(e) => self.planner.error(format!("{title}: cannot open a file dialog: {e}")),
        }
    }

    /// The file dialog open, if one is.
    pub(super) fn chooser(&self) -> Option<&Chooser> {
        self.chooser.as_ref()
    }

    /// Act on the file dialog's answer once it has come.
    pub(super) fn take_choice(&mut self) {
        let Some(c) = &self.chooser else { return };
        let answer = match c.answer.try_recv() {
            Ok(answer) => answer,
            Err(TryRecvError::Empty) => return,
            Err(TryRecvError::Disconnected) => None,
        };
        let Some(Chooser { choice, title, save, .. }) = self.chooser.take() else { return };
        // rfd cannot tell a cancelled dialog from a desktop without a portal, so an empty answer says how
        // to go on without one.
        let Some(path) = answer else {
            self.planner.info(format!(
                "{title}: no file chosen. If no dialog appeared, this desktop has no xdg-desktop-portal: type the path into File path and press {}.",
                if save { "Save to File path" } else { "Load path" }
            ));
            return;
        };
        match choice {
            Choice::OpenPlan(k) => self.open_plan(k, &path),
            Choice::SavePlan(k) => {
                self.planner.save_plan(k, Some(path));
            }
            Choice::LoadPatient => self.load_patient(path),
            Choice::LoadTopography => self.load_topography(path),
            Choice::SaveReport => self.write_report(&path),
            Choice::SaveBefore { k, rest, then } => {
                if self.planner.save_plan(k, Some(path)) {
                    self.save_then(rest, then);
                }
            }
        }
    }

    /// The report of the plan shown (both in compare mode), from the results on screen: refused while one
    /// is not up to date, so that the record never holds a result of another plan than the one named.
    fn write_report(&mut self, path: &Path) {
        let slots: Vec<PlanId> = if self.planner.compare { PlanId::BOTH.to_vec() } else { vec![self.planner.active] };
        let mut shown = vec![];
        for &k in &slots {
            let slot = &self.planner.slots[k];
            let current = self.planner.freshness(k) == super::state::Freshness::Current;
            match slot.shown.as_ref().filter(|_| current) {
                Some(p) if p.result.is_ok() => shown.push(Arc::clone(p)),
                _ => {
                    self.planner.error(format!(
                        "Report: plan {}'s result is not up to date yet; write the report once its map is.",
                        slot.name
                    ));
                    return;
                }
            }
        }
        let Some(gpu) = self.gpu.as_ref() else {
            self.planner.error("Report: no GPU device for its pictures.");
            return;
        };
        let plans: Vec<(&keratoplan_core::plan::Plan, &keratoplan_core::study::Outcome)> =
            shown.iter().filter_map(|p| p.result.as_ref().ok().map(|o| (&p.plan, o))).collect();
        let written = crate::report::report_html(&shown[0].eye, &plans, &gpu.gpu, &gpu.renderer)
            .map_err(|e| e.to_string())
            .and_then(|html| std::fs::write(path, html).map_err(|e| format!("writing {}: {e}", path.display())));
        match written {
            Ok(()) => self.planner.info(format!("Report written to {}", path.display())),
            Err(e) => self.planner.error(format!("Report: {e}")),
        }
    }

    /// Save the plans `ks` (asking for a file where one has none), then do `then`; stop at the first that
    /// is not saved, so nothing unsaved is dropped.
    fn save_then(&mut self, ks: Vec<PlanId>, then: Pending) {
        let mut ks = ks.into_iter();
        while let Some(k) = ks.next() {
            if self.planner.slots[k].doc.path.is_none() {
                let title = format!("Save plan {}", self.planner.slots[k].name);
                self.choose(Choice::SaveBefore { k, rest: ks.collect(), then }, &title);
                return;
            }
            if !self.planner.save_plan(k, None) {
                return;
            }
        }
        self.perform(then);
    }

    /// Read the file first (a broken one is reported and changes nothing), then ask before replacing
    /// unsaved work.
    pub(super) fn open_plan(&mut self, k: PlanId, p: &Path) {
        if let Some(doc) = self.planner.read_plan(p) {
            self.guard(Pending::OpenPlan(k, Box::new(doc)));
        }
    }

    pub(super) fn load_patient(&mut self, p: PathBuf) {
        let mut s = self.planner.settings.clone();
        s.patient_file = Some(p);
        s.topography_file = None;
        self.planner.reload_eye(s);
    }

    pub(super) fn load_topography(&mut self, p: PathBuf) {
        let mut s = self.planner.settings.clone();
        s.topography_file = Some(p);
        self.planner.reload_eye(s);
    }

    /// Run an action that would drop unsaved changes only after asking.
    pub(super) fn guard(&mut self, action: Pending) {
        let dirty = match &action {
            Pending::Close => self.planner.any_dirty(),
            Pending::NewPlan(k) | Pending::OpenPlan(k, _) => self.planner.slots[*k].doc.is_dirty(),
        };
        if dirty { self.pending = Some(action) } else { self.perform(action) }
    }

    pub(super) fn perform(&mut self, action: Pending) {
        match action {
            Pending::Close => self.close_confirmed = true,
            Pending::NewPlan(k) => self.planner.new_plan(k),
            Pending::OpenPlan(k, doc) => self.planner.install_plan(k, *doc),
        }
    }

    pub(super) fn prompt(&mut self, ctx: &egui::Context) {
        let Some(action) = self.pending.clone() else { return };
        let mut answer = None;
        egui::Modal::new(egui::Id::unique("unsaved")).show(ctx, |ui| {
            ui.heading("Unsaved changes");
            let which: Vec<&str> = match &action {
                Pending::Close => self.planner.slots.iter().filter(|s| s.doc.is_dirty()).map(|s| s.name).collect(),
                Pending::NewPlan(k) | Pending::OpenPlan(k, _) => vec![self.planner.slots[*k].name],
            };
            ui.label(format!("Plan {} has changes that are not saved to a file.", which.join(" and ")));
            ui.horizontal(|ui| {
                if ui.button("Save").clicked() {
                    answer = Some("save");
                }
                if ui.button("Discard").clicked() {
                    answer = Some("discard");
                }
                if ui.button("Cancel").clicked() {
                    answer = Some("cancel");
                }
            });
        });
        match answer {
            Some("save") => {
                let ks: Vec<PlanId> = match &action {
                    Pending::Close => {
                        PlanId::BOTH.into_iter().filter(|&k| self.planner.slots[k].doc.is_dirty()).collect()
                    }
                    Pending::NewPlan(k) | Pending::OpenPlan(k, _) => vec![*k],
                };
                self.pending = None;
                self.save_then(ks, action);
            }
            Some("discard") => {
                self.pending = None;
                self.perform(action);
            }
            Some(_) => self.pending = None,
            None => {}
        }
    }

    pub(super) fn recovered_banner(&mut self, ui: &mut egui::Ui) {
        if self.planner.recovered.is_none() {
            return;
        }
        ui.horizontal(|ui| {
            ui.label(
                RichText::new("The last session did not exit cleanly; its plans were autosaved.")
                    .color(Color32::from_rgb(160, 80, 0)),
            );
            if ui.button("Restore them").clicked() {
                self.planner.restore_recovered();
            }
            if ui.button("Discard them").clicked() {
                self.planner.discard_recovered();
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use std::num::NonZeroU32;
    use std::ptr::NonNull;

    use raw_window_handle::{WaylandWindowHandle, XcbWindowHandle};

    use super::*;

    /// A window that is nothing but its handle.
    struct Window(RawWindowHandle);

    impl HasWindowHandle for Window {
        fn window_handle(&self) -> Result<WindowHandle<'_>, HandleError> {
            // SAFETY: the handles below are never dereferenced (the Wayland one is only matched on).
            Ok(unsafe { WindowHandle::borrow_raw(self.0) })
        }
    }

    #[test]
    fn a_file_dialog_is_given_the_x11_window_by_its_id_and_no_wayland_window() {
        let id: u32 = 0x3a0_0007;
        let xlib = Window(RawWindowHandle::Xlib(XlibWindowHandle::new(id.into())));
        let parent = ParentWindow::of(&xlib);
        assert_eq!(parent, Some(ParentWindow { xid: id.into() }));
        assert_eq!(parent.map(|p| p.to_string()).as_deref(), Some("0x3a00007"));
        // What rfd hands the portal ("x11:3a00007") is read from this handle.
        let handed = parent.map(|p| p.window_handle().map(|h| h.as_raw()));
        assert!(
            matches!(handed, Some(Ok(RawWindowHandle::Xlib(h))) if h.window == std::os::raw::c_ulong::from(id)),
            "{handed:?}"
        );
        assert!(parent.is_some_and(|p| p.display_handle().is_err()), "no display is claimed");

        let xcb = NonZeroU32::new(id).map(|w| Window(RawWindowHandle::Xcb(XcbWindowHandle::new(w))));
        assert_eq!(xcb.and_then(|w| ParentWindow::of(&w)), parent, "XCB names the same window");

        let wayland = Window(RawWindowHandle::Wayland(WaylandWindowHandle::new(NonNull::dangling())));
        assert_eq!(ParentWindow::of(&wayland), None);
    }
}
