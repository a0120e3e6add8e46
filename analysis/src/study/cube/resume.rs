//! Resume fingerprints: what decides that a model (or the contact sheet) on disk is current.
//!
//! A model is up to date when its OBJ and record exist, the record's recipe hash equals the
//! current one, and the OBJ has the recorded size. The recipe hash is the FNV-1a hash (64 bit)
//! of a JSON object holding [`RECIPE_VERSION`], the coordinate, the content fingerprint of each
//! base it is made from, the seed, and the normalisation and detail settings (and, for morphs,
//! the weight and the morph settings). FNV-1a: `h₀ = 0xcbf29ce484222325`,
//! `hᵢ₊₁ = (hᵢ ⊕ byteᵢ) · 0x100000001b3 (mod 2⁶⁴)`. These are content fingerprints, not a
//! security hash.

use std::path::Path;

use super::layout::{ModelKind, ModelPlan};
use super::records::ModelRecord;
use super::spec::CubeSpec;

/// Version of the construction, part of every recipe hash: bump it whenever a change of the
/// code changes the models, so that resumed runs rebuild them.
pub const RECIPE_VERSION: u32 = 5;

pub use crate::study::fingerprint::fnv64;

/// The recipe hash of model `m`; `fingerprints[i]` is the content fingerprint of base `i`.
pub fn recipe_hash(spec: &CubeSpec, fingerprints: &[String], m: &ModelPlan) -> String {
    let recipe = match m.kind {
        ModelKind::Base(i) => serde_json::json!({
            "version": RECIPE_VERSION,
            "coords": m.coords,
            "base": fingerprints[i],
            "seed": spec.seed,
            "normalisation": spec.normalisation,
            "detail": spec.detail,
        }),
        ModelKind::Morph { s1, s2, w } => serde_json::json!({
            "version": RECIPE_VERSION,
            "coords": m.coords,
            "s1": fingerprints[s1],
            "s2": fingerprints[s2],
            "w": w,
            "seed": spec.seed,
            "normalisation": spec.normalisation,
            "detail": spec.detail,
            "morph": spec.morph,
        }),
    };
    fnv64(recipe.to_string().as_bytes())
}

fn read_record(dir: &Path, stem: &str) -> Option<ModelRecord> {
    let text = std::fs::read_to_string(dir.join(format!("{stem}.json"))).ok()?;
    serde_json::from_str(&text).ok()
}

/// The record of model `stem` in `dir` if it is up to date for recipe `hash` (record readable,
/// same hash, OBJ present with the recorded size); `None` means it must be built.
pub fn up_to_date(dir: &Path, stem: &str, hash: &str) -> Option<ModelRecord> {
    let rec = read_record(dir, stem)?;
    let len = std::fs::metadata(dir.join(&rec.obj)).ok()?.len();
    (rec.recipe_hash == hash && len == rec.obj_bytes).then_some(rec)
}

/// The fingerprint of a contact sheet showing `records` (in that order) with `tile`-pixel
/// views in `columns` columns.
pub fn sheet_hash(records: &[ModelRecord], tile: u32, columns: u32) -> String {
    let joined: String = records.iter().map(|r| r.recipe_hash.as_str()).collect();
    // `sheet-2`: the layout of `crate::contact_sheet` (a sheet drawn before it is redrawn).
    fnv64(format!("{joined}/{tile}/{columns}/sheet-2").as_bytes())
}

/// The contact-sheet fingerprint recorded in an earlier `cube.json`, if any.
pub fn previous_sheet_hash(path: &Path) -> Option<String> {
    let text = std::fs::read_to_string(path).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    v.get("contact_sheet_hash")?.as_str().map(str::to_owned)
}
