//! The ground-truth sidecar (`NAME.json` beside `NAME.png` / `NAME.exr`, docs/conventions.md §5): the
//! renderer's one schema ([`renderer::sidecar`], read leniently: every field optional, unknown
//! fields ignored), plus what the analysis derives from it ([`SidecarExt`]: the lighting and the
//! methods' [`Context`]).

pub use renderer::sidecar::{
    CameraRecord, ModelRecord, SensorRecord, Sidecar, SunRecord, sidecar_path,
};

use std::path::Path;
use std::sync::Arc;

use crate::error::Result;
use crate::lighting::Lighting;
use crate::methods::Context;
use crate::methods::cbc::SceneGeometry;

/// The analysis's view of a [`Sidecar`]: its lighting and what the methods may know from it.
pub trait SidecarExt {
    /// Phase angle and Sun azimuth, when both are recorded.
    fn lighting(&self) -> Option<Lighting>;
    /// What the methods may know from this sidecar: the lighting, the focal length
    /// ([`Sidecar::focal_px`]) and the body's radius ([`Sidecar::body_radius`]).
    fn context(&self) -> Context;
    /// [`context`](SidecarExt::context) and the rendering geometry CbC needs
    /// ([`SceneGeometry::from_sidecar`]; `path` names the sidecar in its errors).
    fn context_with_geometry(&self, path: &Path) -> Result<Context>;
}

impl SidecarExt for Sidecar {
    fn lighting(&self) -> Option<Lighting> {
        self.phase_azimuth_deg()
            .map(|(phase, azimuth)| Lighting::new(phase, azimuth))
    }

    fn context(&self) -> Context {
        Context {
            lighting: self.lighting(),
            f_px: self.focal_px(),
            body_radius: self.body_radius(),
            ..Context::default()
        }
    }

    fn context_with_geometry(&self, path: &Path) -> Result<Context> {
        Ok(Context {
            scene: Some(Arc::new(SceneGeometry::from_sidecar(self, path)?)),
            ..self.context()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn context_from_a_sidecar() {
        let json = r#"{
            "resolution": [1024, 1024], "fov_deg": 10.0,
            "sun": {"phase_deg": 30.0, "azimuth_deg": 45.0},
            "model": {"volume": 33.510321638291124}, "future": true
        }"#;
        let s = Sidecar::from_json(json, Path::new("x.json")).unwrap();
        assert_eq!(s.lighting(), Some(Lighting::new(30.0, 45.0)));
        let ctx = s.context();
        assert!((ctx.f_px.unwrap() - 512.0 / 5f64.to_radians().tan()).abs() < 1e-9);
        assert!((ctx.body_radius.unwrap() - 2.0).abs() < 1e-12);
        let none = Sidecar::from_json(r#"{"sun": {"phase_deg": 30.0}}"#, Path::new("x.json"));
        assert_eq!(none.unwrap().context().lighting, None);
    }
}
