//! Where the simulated Motive's rigid-body poses come from.

use std::time::Duration;

/// One rigid body of a [`Scene`]: its Streaming ID, its Motive asset name and, at a given
/// time, its true pose (Z-up world, metres, quaternion `[x, y, z, w]`).
#[derive(Debug, Clone, PartialEq)]
pub struct SceneBody {
    /// Streaming ID.
    pub id: i32,
    /// Asset name (the station matches it against the drone's name, as Crazyswarm2 does).
    pub name: String,
    /// True position, metres, Z-up.
    pub position: [f32; 3],
    /// True orientation, unit quaternion `[x, y, z, w]`.
    pub orientation: [f32; 4],
}

impl SceneBody {
    /// A body at `position` with identity orientation.
    pub fn at(id: i32, name: impl Into<String>, position: [f32; 3]) -> Self {
        Self { id, name: name.into(), position, orientation: [0.0, 0.0, 0.0, 1.0] }
    }
}

/// A source of true body poses for the simulated Motive: a fixed scene, simulated drones, …
///
/// The body list (ids and names) must not change between calls; the simulated Motive
/// describes it once in MODELDEF.
pub trait Scene: Send + 'static {
    /// The bodies and their true poses at `t` since the server started, written into `out`
    /// (cleared by the caller), so a tick allocates nothing once `out` has grown.
    fn poses(&mut self, t: Duration, out: &mut Vec<SceneBody>);
}

/// Bodies that never move.
#[derive(Debug, Clone, Default)]
pub struct FixedScene(pub Vec<SceneBody>);

impl Scene for FixedScene {
    fn poses(&mut self, _t: Duration, out: &mut Vec<SceneBody>) {
        out.extend(self.0.iter().cloned());
    }
}

/// A scene from a closure, e.g. one reading the simulated drones' state.
pub struct FnScene<F>(pub F);

impl<F: FnMut(Duration, &mut Vec<SceneBody>) + Send + 'static> Scene for FnScene<F> {
    fn poses(&mut self, t: Duration, out: &mut Vec<SceneBody>) {
        (self.0)(t, out)
    }
}
