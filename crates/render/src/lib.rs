//! GPU rendering with wgpu: the cornea coloured by a field, displaced to show the gaping cuts, with
//! overlays; one offscreen path for the window and for headless PNG export. No egui types here.

pub mod bench;
pub mod camera;
pub mod export;
pub mod gpu;
pub mod probe;
pub mod renderer;
pub mod scene;

pub use camera::{Camera, CameraKind};
pub use gpu::{Gpu, GpuError};
pub use renderer::{Frame, Renderer};
pub use scene::{DEFAULT_DISPLACEMENT_SCALE, Scene, View};
