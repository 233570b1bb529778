//! The keratoplan application: the desktop planner (`app`) and the command line (`cli`) over the core
//! library (`keratoplan_core`) and the renderer (`keratoplan_render`).

pub mod app;
pub mod report;
