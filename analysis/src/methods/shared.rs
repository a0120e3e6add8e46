//! What several methods derive from the same image, computed once per image.
//!
//! The study and `analyze` run every method on an image in turn, on one thread. Each method
//! used to repeat the detection ([`detect`]: about 0.1 G instructions on a 1024² frame), CoB,
//! IWC and the phase-corrected forms the body mask, `ef` and `ef-trim` the limb points, `auto`
//! and `auto-all` the shape features ([`crate::selection::ShapeFeatures::of`]). Each
//! thread now keeps the facts of the last [`KEPT`] images it saw ([`facts`]): a method asking
//! about an image equal to one of them, pixel for pixel (compared in full, bit for bit), gets
//! the answers derived before, which are the answers it would compute afresh; any other image
//! gets a fresh entry. Nothing here depends on the order in which methods run.

use std::cell::{OnceCell, RefCell};
use std::rc::Rc;

use crate::error::Refusal;
use crate::image_io::Image;
use crate::segment::{Detection, body_mask, detect};

/// Images whose facts each thread keeps (the current one, and one that a nested task on the
/// same thread may have interleaved with it).
pub const KEPT: usize = 2;

/// The facts derived so far from one image.
pub struct Facts {
    image: Image,
    detection: OnceCell<Result<Detection, Refusal>>,
    body_mask: OnceCell<Vec<bool>>,
    /// Memoised values keyed by what they depend on besides the image (e.g. EF's limb points
    /// for a threshold and a lighting).
    memo: RefCell<Vec<(MemoKey, Rc<dyn std::any::Any>)>>,
}

/// What a memoised value depends on besides the image: a name and bit patterns of parameters.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MemoKey {
    pub what: &'static str,
    pub params: Vec<u64>,
}

impl Facts {
    fn new(image: &Image) -> Self {
        Self {
            image: image.clone(),
            detection: OnceCell::new(),
            body_mask: OnceCell::new(),
            memo: RefCell::new(Vec::new()),
        }
    }

    /// Whether `image` is this entry's image, bit for bit.
    fn holds(&self, image: &Image) -> bool {
        self.image.width == image.width
            && self.image.height == image.height
            && self.image.data.len() == image.data.len()
            && self
                .image
                .data
                .chunks(256)
                .zip(image.data.chunks(256))
                .all(|(a, b)| same_bits(a, b))
    }

    /// The image these facts are of.
    pub fn image(&self) -> &Image {
        &self.image
    }

    /// [`detect`] of the image.
    pub fn detection(&self) -> Result<&Detection, Refusal> {
        self.detection
            .get_or_init(|| detect(&self.image))
            .as_ref()
            .map_err(|r| *r)
    }

    /// [`body_mask`] of the image, after its detection.
    pub fn body_mask(&self) -> Result<&[bool], Refusal> {
        let det = self.detection()?;
        Ok(self.body_mask.get_or_init(|| body_mask(&self.image, det)))
    }

    /// The value stored under `key`, or `make()` stored under it. `make` must depend only on
    /// the image and on what `key` names.
    pub fn memo<T: 'static>(&self, key: MemoKey, make: impl FnOnce() -> T) -> Rc<T> {
        let found = self
            .memo
            .borrow()
            .iter()
            .find(|(k, _)| *k == key)
            .map(|(_, v)| v.clone());
        if let Some(v) = found.and_then(|v| v.downcast::<T>().ok()) {
            return v;
        }
        let value = Rc::new(make());
        self.memo.borrow_mut().push((key, value.clone()));
        value
    }
}

/// Whether the equally long slices `a` and `b` hold the same bits: every pair compared,
/// without stopping at the first difference, so that the loop vectorises ([`Facts::holds`]
/// stops at the first differing block of 256).
fn same_bits(a: &[f32], b: &[f32]) -> bool {
    a.iter()
        .zip(b)
        .fold(0u32, |acc, (x, y)| acc | (x.to_bits() ^ y.to_bits()))
        == 0
}

thread_local! {
    static RECENT: RefCell<Vec<Rc<Facts>>> = const { RefCell::new(Vec::new()) };
}

/// The facts of `image` on this thread: those of an equal image seen last (or among the last
/// [`KEPT`]), else a fresh entry, which displaces the oldest.
pub fn facts(image: &Image) -> Rc<Facts> {
    RECENT.with(|recent| {
        let mut recent = recent.borrow_mut();
        if let Some(k) = recent.iter().position(|f| f.holds(image)) {
            let f = recent.remove(k);
            recent.insert(0, f.clone());
            return f;
        }
        let f = Rc::new(Facts::new(image));
        recent.insert(0, f.clone());
        recent.truncate(KEPT);
        f
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lighting::Lighting;
    use crate::sphere::lambert_sphere;

    #[test]
    fn cached_detection_is_the_fresh_one() {
        let a = lambert_sphere(96, 80, 40.3, 41.7, 20.0, &Lighting::new(30.0, 60.0), 4);
        let fa = facts(&a);
        let fresh = detect(&a).unwrap();
        let cached = fa.detection().unwrap();
        assert_eq!(cached.bbox, fresh.bbox);
        assert_eq!(cached.lit_pixels, fresh.lit_pixels);
        assert_eq!(cached.stats, fresh.stats);
        assert_eq!(fa.body_mask().unwrap(), body_mask(&a, &fresh).as_slice());
        // The same pixels in another allocation: the same entry.
        assert!(Rc::ptr_eq(&facts(&a.clone()), &fa));
        // The body moved by 5 px: a fresh entry, whose detection sees the change.
        let b = lambert_sphere(96, 80, 45.3, 41.7, 20.0, &Lighting::new(30.0, 60.0), 4);
        let fb = facts(&b);
        assert!(!Rc::ptr_eq(&fb, &fa));
        let db = fb.detection().unwrap();
        assert_eq!(db.bbox, detect(&b).unwrap().bbox);
        assert_ne!(db.bbox, cached.bbox);
        // Both are kept; a third image displaces the oldest.
        assert!(Rc::ptr_eq(&facts(&a), &fa));
        let c = Image::zeros(8, 8);
        let fc = facts(&c);
        assert_eq!(fc.detection().err(), Some(Refusal::Blank));
        assert!(Rc::ptr_eq(&facts(&a), &fa));
        assert!(!Rc::ptr_eq(&facts(&b), &fb));
    }

    #[test]
    fn same_bits_is_bitwise_equality() {
        let a: Vec<f32> = (0..300).map(|k| k as f32 * 0.37).collect();
        assert!(same_bits(&a, &a.clone()));
        for (k, other) in [(0, -0.0f32), (299, f32::NAN), (150, a[150] + 1e-5)] {
            let mut b = a.clone();
            b[k] = other;
            assert!(!same_bits(&a, &b), "{k}");
        }
        // 0 and −0 are equal numbers but other bits: a different image.
        let mut z = Image::zeros(16, 20);
        let fz = facts(&z);
        z.data[300] = -0.0;
        assert!(!Rc::ptr_eq(&facts(&z), &fz));
    }

    #[test]
    fn memo_by_key() {
        let img = Image::zeros(4, 4);
        let f = facts(&img);
        let key = |p: u64| MemoKey {
            what: "test",
            params: vec![p],
        };
        let one = f.memo(key(1), || 1.5f64);
        let again = f.memo(key(1), || 2.5f64);
        assert!(Rc::ptr_eq(&one, &again));
        assert_eq!(*f.memo(key(2), || 2.5f64), 2.5);
    }
}
