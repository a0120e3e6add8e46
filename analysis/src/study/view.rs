//! The study's three views: a camera on each principal axis of the normalised model, pointed
//! at its centre of mass (the origin).
//!
//! | view | camera on | looks toward | image up (`−v`) | sees the plane |
//! | --- | --- | --- | --- | --- |
//! | `x` | `+x` | `−x` | `+z` | y–z (the two shortest axes: the roundest outline) |
//! | `y` | `+y` | `−y` | `+z` | x–z |
//! | `z` | `+z` | `−z` | `+y` | x–y (the two longest axes: the largest outline) |
//!
//! After normalisation x is the longest principal axis and z the shortest, so the x view shows
//! every body at its roundest and the z view at its most elongated. The z view cannot keep
//! `+z` as up (it is the boresight), hence `+y`.

use std::fmt;

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// A camera on one principal axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum View {
    /// Camera on `+x`, up `+z`.
    X,
    /// Camera on `+y`, up `+z`.
    Y,
    /// Camera on `+z`, up `+y`.
    Z,
}

impl View {
    /// The three views in order.
    pub const ALL: [View; 3] = [View::X, View::Y, View::Z];

    /// The unit vector from the centre of mass to the camera.
    pub fn axis(self) -> DVec3 {
        match self {
            View::X => DVec3::X,
            View::Y => DVec3::Y,
            View::Z => DVec3::Z,
        }
    }

    /// The camera's up hint.
    pub fn up(self) -> DVec3 {
        match self {
            View::X | View::Y => DVec3::Z,
            View::Z => DVec3::Y,
        }
    }

    /// The name used in file names and tables (`x`, `y`, `z`).
    pub fn name(self) -> &'static str {
        match self {
            View::X => "x",
            View::Y => "y",
            View::Z => "z",
        }
    }

    /// `+x`, `+y`, `+z`: the side of the axis the camera is on.
    pub fn side(self) -> &'static str {
        match self {
            View::X => "+x",
            View::Y => "+y",
            View::Z => "+z",
        }
    }

    /// `+z` or `+y`: the world direction shown as image up.
    pub fn up_name(self) -> &'static str {
        match self {
            View::X | View::Y => "+z",
            View::Z => "+y",
        }
    }

    /// Parses `x`, `y` or `z` (case-insensitive).
    pub fn parse(text: &str) -> Option<View> {
        match text.trim().to_ascii_lowercase().as_str() {
            "x" => Some(View::X),
            "y" => Some(View::Y),
            "z" => Some(View::Z),
            _ => None,
        }
    }
}

impl fmt::Display for View {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn up_is_never_the_boresight_and_image_axes_are_the_other_two() {
        for v in View::ALL {
            let z = -v.axis();
            assert!(z.cross(v.up()).length() > 0.99, "{v}");
            // docs/conventions.md §1: x = z × up, y = z × x; image up (−y) is the up hint.
            let x = z.cross(v.up()).normalize();
            let y = z.cross(x);
            assert!((-y - v.up()).length() < 1e-12, "{v}");
            assert_eq!(View::parse(v.name()), Some(v));
        }
        assert_eq!(View::parse("W"), None);
    }
}
