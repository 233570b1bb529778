//! The desktop planner's application side. So far: the background worker that keeps results current
//! (the egui panels and viewport come with the planner issue).

pub mod worker;
