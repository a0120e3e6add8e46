//! The methods on a 1024×1024 image of a lumpy, asteroid-like Lambertian body (overlapping
//! ellipsoids in closed form, about 360 px across, phase 40°). Target: < 0.3 s for the four
//! default ones; the paper study's six together, sharing one detection per image
//! (`methods::shared`), with and without the AVX2 kernels (`analysis::simd`), against the
//! detection alone.

use std::hint::black_box;

use analysis::methods::{Context, Method, Options, by_name};
use analysis::segment::detect;
use analysis::synthetic::{asteroid_lobes, quantise, render_lobes};
use analysis::{Image, Lighting};
use criterion::{Bencher, Criterion, criterion_group, criterion_main};

fn scene() -> (Image, Context) {
    let lighting = Lighting::new(40.0, 30.0);
    let img = render_lobes(
        1024,
        1024,
        &asteroid_lobes(497.3, 530.6, 180.0),
        &lighting,
        2,
    );
    // As an 8-bit sensor would give it.
    let img = quantise(&img, 230.0);
    let ctx = Context {
        lighting: Some(lighting),
        ..Context::default()
    };
    (img, ctx)
}

/// The methods named, with their default options.
fn methods(names: &[&str]) -> Vec<Box<dyn Method>> {
    names
        .iter()
        .map(|n| by_name(n, &Options::default()).unwrap())
        .collect()
}

/// Times `methods` run one after another on each `fresh()` image, as a study runs them.
fn in_turn<'a>(
    b: &mut Bencher,
    methods: &[Box<dyn Method>],
    fresh: &impl Fn() -> &'a Image,
    ctx: &Context,
) {
    b.iter(|| {
        let img = fresh();
        for m in methods {
            black_box(m.estimate(black_box(img), ctx)).ok();
        }
    })
}

fn bench(c: &mut Criterion) {
    let (img, ctx) = scene();
    // Three copies that differ in one corner pixel, taken in turn: more than a thread keeps
    // (`methods::shared::KEPT`), so that every call finds the facts of its image afresh, as
    // the first method on a new image does.
    let variants: Vec<Image> = (0..=analysis::methods::shared::KEPT)
        .map(|k| {
            let mut v = img.clone();
            v.data[0] += k as f32 * 1e-3;
            v
        })
        .collect();
    let next = std::cell::Cell::new(0usize);
    let fresh = || {
        next.set(next.get() + 1);
        &variants[next.get() % variants.len()]
    };
    let mut group = c.benchmark_group("asteroid-1024");
    group.sample_size(10);
    for name in ["cob", "iwc", "cls", "cls-bin", "ef", "ef-trim"] {
        let m = by_name(name, &Options::default()).unwrap();
        group.bench_function(name, |b| {
            b.iter(|| black_box(m.estimate(black_box(fresh()), &ctx)))
        });
    }
    // A fresh CLS for every image: no cached template spectra, as in a study whose images all
    // differ in lighting or size.
    group.bench_function("cls (cold cache)", |b| {
        b.iter(|| {
            let m = by_name("cls", &Options::default()).unwrap();
            black_box(m.estimate(black_box(fresh()), &ctx))
        })
    });
    let four = methods(&["cob", "iwc", "cls", "ef"]);
    group.bench_function("all four", |b| in_turn(b, &four, &fresh, &ctx));
    // The paper study's six, in its order, on the same image: one detection between them.
    let six = methods(&["cob", "iwc", "cls-bin", "ef", "cls", "ef-trim"]);
    group.bench_function("paper study's six", |b| in_turn(b, &six, &fresh, &ctx));
    // The same six with the AVX2 kernels forbidden (`analysis::simd`): the ratio of the two
    // lines is their gain, measured in one process.
    let allowed = analysis::simd::set_avx2_allowed(false);
    group.bench_function("paper study's six (baseline kernels)", |b| {
        in_turn(b, &six, &fresh, &ctx)
    });
    analysis::simd::set_avx2_allowed(allowed);
    group.bench_function("detect (what each method repeated before)", |b| {
        b.iter(|| black_box(detect(black_box(&img))).ok())
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
