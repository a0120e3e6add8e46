//! The checks every part's `validate` shares (scene, sensor, camera, Sun, body, settings): each
//! answers the offending key and what is wrong with it, never a panic.

use glam::DVec3;

/// What a `validate` reports: the offending key (dotted, relative to the part checked) and
/// what is wrong with it.
pub type Invalid = (String, String);

pub(crate) fn bad<T>(key: &str, message: impl Into<String>) -> Result<T, Invalid> {
    Err((key.to_string(), message.into()))
}

pub(crate) fn finite(key: &str, x: f64) -> Result<(), Invalid> {
    if x.is_finite() {
        Ok(())
    } else {
        bad(key, format!("must be a finite number, got {x}"))
    }
}

pub(crate) fn positive(key: &str, x: f64) -> Result<(), Invalid> {
    finite(key, x)?;
    if x > 0.0 {
        Ok(())
    } else {
        bad(key, format!("must be positive, got {x}"))
    }
}

pub(crate) fn non_negative(key: &str, x: f64) -> Result<(), Invalid> {
    finite(key, x)?;
    if x >= 0.0 {
        Ok(())
    } else {
        bad(key, format!("must not be negative, got {x}"))
    }
}

pub(crate) fn in_range(key: &str, x: f64, lo: f64, hi: f64) -> Result<(), Invalid> {
    finite(key, x)?;
    if (lo..=hi).contains(&x) {
        Ok(())
    } else {
        bad(key, format!("must be in [{lo}, {hi}], got {x}"))
    }
}

pub(crate) fn finite_vector(key: &str, v: DVec3) -> Result<(), Invalid> {
    if v.is_finite() {
        Ok(())
    } else {
        bad(
            key,
            format!("must have finite components, got {:?}", v.to_array()),
        )
    }
}

pub(crate) fn int_in(key: &str, x: u32, lo: u32, hi: u32) -> Result<(), Invalid> {
    if (lo..=hi).contains(&x) {
        Ok(())
    } else {
        bad(key, format!("must be an integer in [{lo}, {hi}], got {x}"))
    }
}
