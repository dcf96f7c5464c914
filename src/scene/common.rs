//! What every system's drawing shares: the frame's inputs ([`View`]) and the palette.

use glam::Vec3;

use crate::dynamics::SystemKind;
use crate::render::{Color, Ground};

/// Everything a frame of a system needs beyond the renderer's own state.
#[derive(Clone, Copy, Debug)]
pub struct View<'a> {
    pub system: SystemKind,
    /// Parameter values in declaration order.
    pub params: &'a [f64],
    /// Public state.
    pub state: &'a [f64],
    /// Inputs now.
    pub input: &'a [f64],
    /// Recent bob positions, oldest first (pendulum trail) [m, world frame].
    pub trail: &'a [Vec3],
    /// Drawn propeller angle [rad] (integrated from omega at a viewable rate by the caller).
    pub propeller_angle: f32,
    /// The world point [m] drawn at the renderer's origin: positions are taken relative to it in
    /// f64 before they become f32 (see [`super::render_origin`]). Zero but for a robot far out.
    pub origin: [f64; 3],
}

pub(crate) const STEEL: Color = [0.55, 0.57, 0.6, 1.0];
pub(crate) const DARK: Color = [0.08, 0.08, 0.09, 1.0];
pub(crate) const ACCENT: Color = [0.9, 0.35, 0.08, 1.0];
pub(crate) const BLUE: Color = [0.1, 0.3, 0.8, 1.0];
pub(crate) const GROUND: Color = [0.78, 0.78, 0.74, 1.0];

/// Blue at 0, green at 1, red at 2 and above: for tension relative to its value at rest.
pub(crate) fn heat(t: f32) -> Color {
    let t = t.clamp(0.0, 2.0);
    if t < 1.0 {
        [0.05, 0.2 + 0.6 * t, 0.9 - 0.8 * t, 1.0]
    } else {
        [0.9 * (t - 1.0) + 0.05, 0.8 - 0.7 * (t - 1.0), 0.1, 1.0]
    }
}

/// The floor at height 0: a grid of `spacing` [m] with a major line every `major_every` cells,
/// centred at `center`, fading out `extent` [m] from it.
pub(crate) fn floor(center: [f32; 2], extent: f32, spacing: f32, major_every: f32) -> Ground {
    Ground { height: 0.0, spacing, major_every, center, extent, color: GROUND }
}
