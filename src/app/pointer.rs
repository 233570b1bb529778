//! Where the pointer is, straight from the X server: the workers' watch threads ask it before they take
//! a drag's pointer as resting (`Worker::watch_pointer`). The window itself learns of a move only at its
//! next frame, which on a software rasterizer can be tens of milliseconds late.

use x11rb::connection::Connection;
use x11rb::protocol::xproto::ConnectionExt;

use super::worker::PointerProbe;

/// A probe of the pointer's position on the root window of the X server that `DISPLAY` names, on a
/// connection of its own; None when there is no such server or it does not answer a first query.
pub fn x11_probe() -> Option<PointerProbe> {
    let (conn, screen) = x11rb::connect(None).ok()?;
    let root = conn.setup().roots.get(screen)?.root;
    let query = move || {
        let reply = conn.query_pointer(root).ok()?.reply().ok()?;
        Some([i32::from(reply.root_x), i32::from(reply.root_y)])
    };
    query()?;
    Some(Box::new(query))
}
