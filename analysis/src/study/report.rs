//! The study's report: `report.md` and a self-contained `report.html` (figures inline), both
//! made from one document model so they always say the same.
//!
//! It gives the setup (the paper's form of each choice, or this project's), per method the max,
//! mean and median CEE and where the max is, the best method per layer, the study's published
//! findings beside ours with agreement said plainly, the figures, failures and stage times.
//! A sweep's report ([`write_sweep`]) gives the sweep, at which value each method stops being
//! usable per layer, the median CEE per value, the figure, failures and stage times.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use base64::Engine as _;
use renderer::scene::BounceSampling;

use super::error_cubes::{FinalCell, MethodStats, method_stats};
use super::estimates::is_paper_form;
use super::outcome::Timings;
use super::paper_findings::{
    BestOn, BestOnSome, Close, LargeError, LayerTrend, MaximumOn, Versatile, paper_findings,
};
use super::results::StudyResults;
use super::spec::RenderPlan;
use super::sweep_results::SweepResults;
use super::sweep_spec::Parameter;
use super::table::Row;
use super::view::View;
use crate::atomic_write;
use crate::error::Result;

/// A block of the report.
enum Block {
    Heading(u8, String),
    Para(String),
    List(Vec<String>),
    Table(Vec<String>, Vec<Vec<String>>),
    Figure(PathBuf, String),
}

/// The samples a plan spends, as the report states them: a fixed count, or adaptive sampling's
/// target under its ceiling; the bounces; and the named options that change how the samples
/// are spent (interreflection from a share of them, filtered).
fn sampling_line(plan: &RenderPlan) -> String {
    let samples = match (plan.target, plan.centroid_target_px) {
        (None, None) => format!("{} samples per pixel", plan.spp),
        (target, centroid) => {
            let goals: Vec<String> = [
                target.map(|t| format!("{} % estimated relative error per pixel", 100.0 * t)),
                centroid.map(|t| format!("{t} px estimated error of the centroids")),
            ]
            .into_iter()
            .flatten()
            .collect();
            format!(
                "adaptive: {}, at most {} samples per pixel",
                goals.join(" and "),
                plan.spp
            )
        }
    };
    let bounces = match (plan.max_bounces, plan.bounce_sampling) {
        (1, _) => String::new(),
        (_, BounceSampling::Horizon) => {
            ", first bounces drawn from the BRDF and toward each facet's horizon".into()
        }
        (_, BounceSampling::Brdf) => ", bounces drawn from the BRDF".into(),
    };
    let mut options = Vec::new();
    if plan.indirect_fraction < 1.0 {
        options.push(format!(
            "interreflection from {} of the samples",
            plan.indirect_fraction
        ));
    }
    if plan.indirect_filter_px > 0 {
        options.push(format!(
            "interreflection filtered over {} px",
            plan.indirect_filter_px
        ));
    }
    let options: String = options.iter().map(|o| format!(", {o}")).collect();
    format!(
        "{samples}, {} lit path vertices{bounces}{options}",
        plan.max_bounces
    )
}

fn px3(x: Option<f64>) -> String {
    x.map_or("–".into(), |x| format!("{x:.3}"))
}

fn px(x: Option<f64>) -> String {
    x.map_or("–".into(), |x| format!("{x:.2}"))
}

fn pct(x: Option<f64>) -> String {
    x.map_or("–".into(), |x| format!("{:.2} %", 100.0 * x))
}

fn coords(c: [u8; 3]) -> String {
    format!("({},{},{})", c[0], c[1], c[2])
}

fn label(method: &str) -> String {
    let what = crate::methods::entry(method).map_or("", |e| e.description);
    let form = if is_paper_form(method) {
        "paper's form"
    } else {
        "this project's variant"
    };
    format!("{what} — {form}")
}

/// Rows of `method` at the model `coords` (any view, or one).
fn cee_at(rows: &[Row], method: &str, c: [u8; 3], view: Option<View>) -> Option<f64> {
    rows.iter()
        .filter(|r| r.method == method && r.coords == c && view.is_none_or(|v| r.view == v))
        .filter_map(|r| r.cee_px)
        .reduce(f64::max)
}

fn wins(fin: &[FinalCell], method: &str, keep: impl Fn(&FinalCell) -> bool) -> usize {
    fin.iter()
        .filter(|f| keep(f) && f.best.as_deref() == Some(method))
        .count()
}

/// The paper's findings ([`paper_findings`]), each with ours and a verdict.
fn findings(res: &StudyResults, stats: &[MethodStats]) -> Vec<Vec<String>> {
    let f = paper_findings();
    let mut out = vec![versatile(res, stats, &f.versatile)];
    out.extend(f.maximum_on.iter().map(|m| maximum_on(res, stats, m)));
    out.push(close(res, stats, &f.close));
    out.push(best_on(res, stats, &f.best_on));
    out.push(layer_trend(res, stats, &f.layer_trend));
    out.push(best_on_some(res, stats, &f.best_on_some));
    out.push(large_error(res, &f.large_error));
    out
}

/// A finding's row when this run cannot check it.
fn not_run(claim: &str) -> Vec<String> {
    vec![claim.to_string(), "–".into(), "not in this run".into()]
}

fn stat<'a>(stats: &'a [MethodStats], method: &str) -> Option<&'a MethodStats> {
    stats.iter().find(|s| s.method == method)
}

/// "`n` `model` `view`" of a method's largest error.
fn max_place(s: &MethodStats) -> String {
    s.max_at
        .as_ref()
        .map_or("–".into(), |(m, n, v)| format!("{n} {m} {v}"))
}

fn versatile(res: &StudyResults, stats: &[MethodStats], claim: &Versatile) -> Vec<String> {
    let method = claim.method.as_str();
    let paper: Vec<&MethodStats> = stats.iter().filter(|s| s.paper_form).collect();
    let Some(ours) = stat(stats, method).filter(|_| paper.len() > 1) else {
        return not_run(&claim.claim);
    };
    let lowest_max = paper
        .iter()
        .filter(|s| s.max_px.is_some())
        .min_by(|a, b| a.max_px.unwrap().total_cmp(&b.max_px.unwrap()));
    let most_wins = paper
        .iter()
        .map(|s| (wins(res.final_paper, &s.method, |_| true), s.method.clone()))
        .max();
    let agrees_max = lowest_max.is_some_and(|s| s.method == method);
    let agrees_wins = most_wins.as_ref().is_some_and(|w| w.1 == method);
    let verdict = match (agrees_max, agrees_wins) {
        (true, true) => "agrees",
        (true, false) | (false, true) => "partly agrees",
        _ => "disagrees",
    };
    vec![
        claim.claim.clone(),
        format!(
            "{}'s worst CEE {} px (lowest of the paper's methods: {}); best paper method on {} of {} models (most: {} with {})",
            short_name(method),
            px(ours.max_px),
            lowest_max.map_or("–".into(), |s| s.method.clone()),
            wins(res.final_paper, method, |_| true),
            res.final_paper.len(),
            most_wins.as_ref().map_or("–".into(), |w| w.1.clone()),
            most_wins.as_ref().map_or(0, |w| w.0),
        ),
        verdict.into(),
    ]
}

fn maximum_on(res: &StudyResults, stats: &[MethodStats], claim: &MaximumOn) -> Vec<String> {
    let Some(s) = stat(stats, &claim.method) else {
        return not_run(&claim.claim);
    };
    let on_model = cee_at(res.rows, &claim.method, claim.model, None);
    let there = s
        .max_at
        .as_ref()
        .is_some_and(|(m, _, _)| *m == cell_stem(claim.model));
    vec![
        claim.claim.clone(),
        format!(
            "max {} px at {}; {}'s worst view {} px",
            px(s.max_px),
            max_place(s),
            claim.body,
            px(on_model)
        ),
        if there {
            "agrees on where".into()
        } else {
            "disagrees on where (pixel values depend on the framing, which the paper does not give)"
                .into()
        },
    ]
}

fn close(res: &StudyResults, stats: &[MethodStats], claim: &Close) -> Vec<String> {
    let rows = res.rows;
    let mut diffs: Vec<f64> = rows
        .iter()
        .filter(|r| r.method == claim.method)
        .filter_map(|r| {
            let c = rows
                .iter()
                .find(|c| c.method == claim.to && c.coords == r.coords && c.view == r.view)?;
            Some((r.cee_px? - c.cee_px?).abs())
        })
        .collect();
    let Some(m) = super::error_cubes::median(&mut diffs) else {
        return not_run(&claim.claim);
    };
    let other_median = stat(stats, &claim.to)
        .and_then(|s| s.median_px)
        .unwrap_or(f64::NAN);
    let (name, other) = (short_name(&claim.method), short_name(&claim.to));
    vec![
        claim.claim.clone(),
        format!(
            "median |CEE_{name} − CEE_{other}| = {m:.2} px over {} images ({other}'s median CEE {other_median:.2} px)",
            diffs.len()
        ),
        if m <= 0.5 * other_median.max(1.0) {
            "agrees".into()
        } else {
            "disagrees".into()
        },
    ]
}

fn best_on(res: &StudyResults, stats: &[MethodStats], claim: &BestOn) -> Vec<String> {
    let cells: Vec<&FinalCell> = res
        .final_paper
        .iter()
        .filter(|f| claim.models.contains(&f.coords))
        .collect();
    if cells.is_empty() || stat(stats, &claim.method).is_none() {
        return not_run(&claim.claim);
    }
    let text: Vec<String> = cells
        .iter()
        .map(|f| {
            let beside: String = claim
                .beside
                .iter()
                .map(|(label, method)| {
                    format!(
                        ", {label} {} px",
                        px(f.means.get(method).copied().flatten())
                    )
                })
                .collect();
            format!(
                "{} {}: best {} ({} px){beside}",
                f.name,
                coords(f.coords),
                f.best.as_deref().unwrap_or("–"),
                px(f.best_cee_px),
            )
        })
        .collect();
    let n_best = cells
        .iter()
        .filter(|f| f.best.as_deref() == Some(claim.method.as_str()))
        .count();
    vec![
        claim.claim.clone(),
        text.join("; "),
        match n_best {
            n if n == cells.len() => "agrees".into(),
            0 => "disagrees".into(),
            _ => "partly agrees".into(),
        },
    ]
}

fn layer_trend(res: &StudyResults, stats: &[MethodStats], claim: &LayerTrend) -> Vec<String> {
    let rows = res.rows;
    let method = claim.method.as_str();
    let Some(s) = stat(stats, method) else {
        return not_run(&claim.claim);
    };
    let good = method_stats(rows, method, |r| r.coords[0] == claim.good_layer);
    let poor = method_stats(rows, method, |r| r.coords[0] == claim.poor_layer);
    let better = match (good.median_px, poor.median_px) {
        (Some(a), Some(b)) => Some(a < b),
        _ => None,
    };
    let there = s
        .max_at
        .as_ref()
        .is_some_and(|(m, _, _)| *m == cell_stem(claim.max_model));
    vec![
        claim.claim.clone(),
        format!(
            "median CEE layer {} {} px, layer {} {} px; max {} px at {}; {}'s worst view {} px",
            claim.good_layer,
            px(good.median_px),
            claim.poor_layer,
            px(poor.median_px),
            px(s.max_px),
            max_place(s),
            claim.max_body,
            px(cee_at(rows, method, claim.max_model, None))
        ),
        match (better, there) {
            (Some(true), true) => "agrees".into(),
            (Some(true), false) => "agrees on the trend, not on where the max is".into(),
            (Some(false), _) => "disagrees".into(),
            (None, _) => format!(
                "not in this run (needs layers {} and {})",
                claim.good_layer, claim.poor_layer
            ),
        },
    ]
}

fn best_on_some(res: &StudyResults, stats: &[MethodStats], claim: &BestOnSome) -> Vec<String> {
    let Some(s) = stat(stats, &claim.method) else {
        return not_run(&claim.claim);
    };
    let counted = |f: &FinalCell| f.coords[0] <= claim.up_to_layer;
    let n = wins(res.final_paper, &claim.method, counted);
    let total = res.final_paper.iter().filter(|f| counted(f)).count();
    vec![
        claim.claim.clone(),
        format!(
            "max {} px at {}; best paper method on {n} of {total} models of layers 1–{}",
            px(s.max_px),
            max_place(s),
            claim.up_to_layer
        ),
        if n > 0 && n < total {
            "agrees that it is best on some".into()
        } else if n == 0 {
            "disagrees: best on none".into()
        } else {
            "disagrees: best on all".into()
        },
    ]
}

fn large_error(res: &StudyResults, claim: &LargeError) -> Vec<String> {
    match cee_at(res.rows, &claim.method, claim.model, Some(claim.view)) {
        Some(e) => vec![
            claim.claim.clone(),
            format!("{e:.2} px"),
            if e > claim.large_px {
                "agrees that it is large".into()
            } else {
                "disagrees: small here".into()
            },
        ],
        None => not_run(&claim.claim),
    }
}

/// A method's name as the paper writes it (`cob` → CoB).
fn short_name(method: &str) -> String {
    match method {
        "cob" => "CoB".into(),
        "iwc" => "IWC".into(),
        other => other.to_uppercase(),
    }
}

/// A model's file stem, `l-r-c`.
fn cell_stem(c: [u8; 3]) -> String {
    format!("{}-{}-{}", c[0], c[1], c[2])
}

/// The setup table's row for the base models' surface detail (`[cube.detail]`).
fn detail_row(detail: &renderer::geometry::detail::DetailSpec) -> Vec<String> {
    let value = if detail.enabled {
        format!(
            "{} craters, {} boulders and fractal roughness (amplitude {}) on every base model",
            detail.craters.count, detail.boulders.count, detail.roughness.amplitude
        )
    } else {
        "none: the base models as published".into()
    };
    vec![
        "surface detail".into(),
        value,
        "this project: the paper adds roughness, craters and boulders but gives no sizes or \
         counts; `scenes/sweeps/detail.toml` measures what a population of them changes"
            .into(),
    ]
}

fn document(res: &StudyResults, figures: &[PathBuf]) -> Vec<Block> {
    let spec = res.spec;
    let plan = res.plan;
    let mut doc = Vec::new();
    doc.push(Block::Heading(
        1,
        format!(
            "Study `{}`{}",
            spec.study.name,
            if res.quick { " (quick run)" } else { "" }
        ),
    ));
    if !spec.study.description.is_empty() {
        doc.push(Block::Para(spec.study.description.clone()));
    }
    let n_models = res.final_paper.len();
    let analog = res.cube.summary.analog;
    doc.push(Block::Para(format!(
        "{} models × {} views × {} methods = {} rows in `results.csv`. Shapes: {}.",
        n_models,
        res.views.len(),
        res.methods.len(),
        res.rows.len(),
        if analog {
            "the built-in ANALOG shapes (generated stand-ins, not the real models)"
        } else {
            "the real shape models (Hebe stands in for Parthenope)"
        }
    )));

    doc.push(Block::Heading(2, "Setup".into()));
    let d = plan.distance_in_radii();
    let f = 0.5 * plan.resolution as f64 / (0.5 * plan.fov_deg).to_radians().tan();
    let r_px = f * (1.0 / d).asin().tan();
    let views: Vec<String> = res
        .views
        .iter()
        .map(|v| format!("{v}: camera on {}, up {}", v.side(), v.up_name()))
        .collect();
    doc.push(Block::Table(
        vec!["setting".into(), "value".into(), "source".into()],
        vec![
            vec!["image".into(), format!("{0}×{0} px, {1}° field of view, {2}-bit PNG (lossless), noiseless, no blur", plan.resolution, plan.fov_deg, plan.bits), "paper".into()],
            vec!["views".into(), views.join("; "), "paper (axes); sides and up: this project".into()],
            vec!["pointing".into(), "boresight on the centre of mass (volume centroid)".into(), "paper".into()],
            vec!["framing".into(), format!("bounding sphere (radius 1) spans {:.0} % of the width: camera at {d:.3} radii, bounding radius {r_px:.1} px", 100.0 * plan.frame_fraction), "this project (the paper does not give it)".into()],
            vec!["Sun".into(), format!("phase {}°, azimuth {}°", plan.phase_deg, plan.azimuth_deg), "paper (phase 0)".into()],
            vec!["reflectance".into(), format!("{:?}", plan.brdf), "paper (Blender Principled defaults)".into()],
            vec!["sampling".into(), sampling_line(plan), "this project (measured, see README)".into()],
            detail_row(&spec.cube.detail),
        ],
    ));
    doc.push(Block::Table(
        vec!["method".into(), "what".into()],
        res.methods
            .iter()
            .map(|m| vec![format!("`{m}`"), label(m)])
            .collect(),
    ));

    doc.push(Block::Heading(2, "Centre-of-mass error per method".into()));
    doc.push(Block::Para(
        "Over every image (each view of each model). CEE in pixels, and as a fraction of the bounding radius in pixels (comparable across framings).".into(),
    ));
    let stats: Vec<MethodStats> = res
        .methods
        .iter()
        .map(|m| method_stats(res.rows, m, |_| true))
        .collect();
    doc.push(Block::Table(
        [
            "method",
            "form",
            "estimates",
            "refused",
            "max px",
            "max at",
            "mean px",
            "median px",
            "max",
            "mean",
            "median",
        ]
        .map(String::from)
        .to_vec(),
        stats
            .iter()
            .map(|s| {
                vec![
                    format!("`{}`", s.method),
                    if s.paper_form { "paper" } else { "variant" }.into(),
                    s.estimated.to_string(),
                    if s.refused.is_empty() {
                        "0".into()
                    } else {
                        s.refused
                            .iter()
                            .map(|(k, n)| format!("{n} {k}"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    },
                    px(s.max_px),
                    s.max_at
                        .as_ref()
                        .map_or("–".into(), |(m, n, v)| format!("{n} {m} {v}")),
                    px(s.mean_px),
                    px(s.median_px),
                    pct(s.max_rel),
                    pct(s.mean_rel),
                    pct(s.median_rel),
                ]
            })
            .collect(),
    ));

    doc.push(Block::Heading(2, "Best method per layer".into()));
    doc.push(Block::Para(
        "Per layer, how many models each method is best on (smallest mean CEE over the views): first among the paper's methods (the final cube), then among all methods run.".into(),
    ));
    for (title, fin) in [
        ("paper's methods", res.final_paper),
        ("all methods", res.final_all),
    ] {
        let candidates: Vec<&String> = res
            .methods
            .iter()
            .filter(|m| title == "all methods" || is_paper_form(m))
            // The selection methods choose among the others; they do not compete here.
            .filter(|m| !crate::methods::is_selection(m))
            .collect();
        let mut header = vec![format!("layer ({title})"), "models".into()];
        header.extend(candidates.iter().map(|m| format!("`{m}`")));
        header.push("median margin px".into());
        let mut table = Vec::new();
        for layer in 1..=9u8 {
            let cells: Vec<&FinalCell> = fin.iter().filter(|f| f.coords[0] == layer).collect();
            if cells.is_empty() {
                continue;
            }
            let mut row = vec![layer.to_string(), cells.len().to_string()];
            for m in &candidates {
                row.push(
                    cells
                        .iter()
                        .filter(|f| f.best.as_deref() == Some(m.as_str()))
                        .count()
                        .to_string(),
                );
            }
            let mut margins: Vec<f64> = cells.iter().filter_map(|f| f.margin_px).collect();
            row.push(px(super::error_cubes::median(&mut margins)));
            table.push(row);
        }
        doc.push(Block::Table(header, table));
    }

    doc.push(Block::Heading(2, "The paper's findings beside ours".into()));
    doc.push(Block::Para(
        "Pixel values depend on the framing, which the paper does not state; where it matters compare the places and the trends, and the relative errors above.".into(),
    ));
    doc.push(Block::Table(
        vec!["paper".into(), "this study".into(), "verdict".into()],
        findings(res, &stats),
    ));
    let pairs: Vec<(&str, &str)> = [
        ("cls-bin", "cls"),
        ("ef", "ef-trim"),
        ("ef", "ef-algebraic"),
    ]
    .into_iter()
    .filter(|(a, b)| res.methods.iter().any(|m| m == a) && res.methods.iter().any(|m| m == b))
    .collect();
    if !pairs.is_empty() {
        doc.push(Block::Heading(
            2,
            "The paper's forms beside this project's variants".into(),
        ));
        let mut table = Vec::new();
        for (a, b) in pairs {
            let (sa, sb) = (
                stats.iter().find(|s| s.method == a).unwrap(),
                stats.iter().find(|s| s.method == b).unwrap(),
            );
            let better = |x: Option<f64>, y: Option<f64>| match (x, y) {
                (Some(x), Some(y)) if y < x => format!("`{b}`"),
                (Some(_), Some(_)) => format!("`{a}`"),
                _ => "–".into(),
            };
            table.push(vec![
                format!("`{a}` vs `{b}`"),
                format!("{} / {}", px(sa.max_px), px(sb.max_px)),
                format!("{} / {}", px(sa.median_px), px(sb.median_px)),
                better(sa.median_px, sb.median_px),
            ]);
        }
        doc.push(Block::Table(
            [
                "paper form vs variant",
                "max px",
                "median px",
                "lower median",
            ]
            .map(String::from)
            .to_vec(),
            table,
        ));
    }

    doc.extend(selection_blocks(res));

    doc.push(Block::Heading(2, "Figures".into()));
    for f in figures
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "png"))
    {
        let stem = f.file_stem().and_then(|s| s.to_str()).unwrap_or("");
        let caption = match stem {
            s if s.starts_with("error_cube_") => format!("Error cube of `{}`", &s[11..]),
            "final_cube" => "Final cube (paper's methods)".into(),
            "final_cube_all" => "Final cube (all methods)".into(),
            "final_cube_layers" => "Final cube, layer by layer".into(),
            "cee_by_layer" => "CEE by layer".into(),
            "selection" => "Method selection from the image: mean CEE per layer".into(),
            "contact_sheet" => {
                "Renders with each method's estimate (dots) and the truth (cross)".into()
            }
            s => s.to_string(),
        };
        doc.push(Block::Figure(f.clone(), caption));
    }

    push_failures_and_time(&mut doc, "Failures", res.failures, &res.timings);
    doc
}

/// The section on the selection methods: per method, each contender's mean and median CEE per
/// layer, the plain answer to "does selection beat the best fixed method", the confusion
/// table of predicted against true layer and how often each method was chosen.
fn selection_blocks(res: &StudyResults) -> Vec<Block> {
    let mut doc = Vec::new();
    if res.selection.is_empty() {
        return doc;
    }
    doc.push(Block::Heading(2, "On-board method selection".into()));
    doc.push(Block::Para(
        "This project's variant of the paper's closing proposal: classify the shape from the \
         image (seven silhouette and shading features), then pick the method. Each image is \
         judged by a selector trained without every model that shares a base model with it \
         (leave-one-base-out: a base's bases are itself, a morph's its two parents). Rule \
         `cell`: the final cube's method at the nearest training image's cell (the paper's \
         proposal); rule `neighbours`: the method with the smallest mean CEE over the nearest \
         training images. The oracle takes each image's best candidate in hindsight."
            .into(),
    ));
    for e in res.selection {
        let all = e.groups.iter().find(|g| g.group == "all");
        let find = |name: &str| all.and_then(|g| g.scores.iter().find(|s| s.name == name));
        let own = format!("{} ({})", e.method, e.rule.name());
        let (auto, fixed, oracle) = (find(&own), find(&e.best_fixed), find("oracle"));
        let verdict = match (auto.and_then(|s| s.mean_px), fixed.and_then(|s| s.mean_px)) {
            (Some(a), Some(f)) => format!(
                "Over all {} images `{own}` has a mean CEE of {a:.3} px against {f:.3} px for \
                 the best fixed method `{}`: selection is {} by {:.1} %{}. The oracle reaches \
                 {} px.",
                e.images,
                e.best_fixed,
                if a < f { "better" } else { "worse" },
                100.0 * (a - f).abs() / f,
                match (auto.map(|s| s.refused), fixed.map(|s| s.refused)) {
                    (Some(ra), Some(rf)) if ra != rf => {
                        format!(" ({ra} images declined against {rf})")
                    }
                    _ => String::new(),
                },
                px3(oracle.and_then(|s| s.mean_px)),
            ),
            _ => format!("`{own}` has no estimate to compare."),
        };
        doc.push(Block::Heading(
            3,
            format!("`{}`: among {}", e.method, e.candidates.join(", ")),
        ));
        doc.push(Block::Para(verdict));
        // Rows: the layers, then all images; columns: every contender's mean CEE.
        let names: Vec<String> = e.groups[0].scores.iter().map(|s| s.name.clone()).collect();
        let mut header = vec!["images".to_string()];
        header.extend(names.iter().map(|n| format!("`{n}` mean px")));
        let table = e
            .groups
            .iter()
            .map(|g| {
                let mut row = vec![format!("{} ({})", g.group, g.images)];
                row.extend(g.scores.iter().map(|s| {
                    if s.refused > 0 {
                        format!("{} ({} declined)", px3(s.mean_px), s.refused)
                    } else {
                        px3(s.mean_px)
                    }
                }));
                row
            })
            .collect();
        doc.push(Block::Table(header, table));
        let layers: Vec<u8> = e.confusion.iter().map(|r| r.true_layer).collect();
        let mut header = vec!["true layer (rows), predicted (columns)".to_string()];
        header.extend(layers.iter().map(|l| format!("layer {l}")));
        let table = e
            .confusion
            .iter()
            .map(|r| {
                let mut row = vec![format!("layer {}", r.true_layer)];
                row.extend(
                    layers
                        .iter()
                        .map(|l| r.predicted.get(l).copied().unwrap_or(0).to_string()),
                );
                row
            })
            .collect();
        doc.push(Block::Table(header, table));
        let chosen: Vec<String> = e.chosen.iter().map(|(m, n)| format!("`{m}` {n}")).collect();
        doc.push(Block::Para(format!(
            "Chosen (rule `{}`): {}; the fallback (the training set's best fixed method) was \
             used on {} images.",
            e.rule.name(),
            chosen.join(", "),
            e.fallbacks
        )));
    }
    doc
}

/// A report's last parts: the images that failed, under `heading` (none: no part), and the
/// time each stage took.
fn push_failures_and_time(
    doc: &mut Vec<Block>,
    heading: &str,
    failures: &[(String, String)],
    t: &Timings,
) {
    if !failures.is_empty() {
        doc.push(Block::Heading(2, heading.into()));
        doc.push(Block::List(
            failures
                .iter()
                .map(|(n, e)| format!("`{n}`: {e}"))
                .collect(),
        ));
    }
    doc.push(Block::Heading(2, "Time".into()));
    doc.push(Block::Table(
        [
            "cube",
            "renders",
            "methods",
            "tables, plots, report",
            "total",
        ]
        .map(String::from)
        .to_vec(),
        vec![
            [t.cube, t.render, t.methods, t.report, t.total]
                .iter()
                .map(|s| format!("{s:.1} s"))
                .collect(),
        ],
    ));
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Inline markup: `code` only.
fn inline_html(text: &str) -> String {
    let mut out = String::new();
    for (k, part) in escape(text).split('`').enumerate() {
        if k % 2 == 1 {
            let _ = write!(out, "<code>{part}</code>");
        } else {
            out.push_str(part);
        }
    }
    out
}

fn markdown(doc: &[Block], out: &Path) -> String {
    let mut md = String::new();
    for b in doc {
        match b {
            Block::Heading(l, t) => {
                let _ = writeln!(md, "{} {t}\n", "#".repeat(*l as usize));
            }
            Block::Para(t) => {
                let _ = writeln!(md, "{t}\n");
            }
            Block::List(items) => {
                for i in items {
                    let _ = writeln!(md, "- {i}");
                }
                md.push('\n');
            }
            Block::Table(h, rows) => {
                let _ = writeln!(md, "| {} |", h.join(" | "));
                let _ = writeln!(md, "|{}", " --- |".repeat(h.len()));
                for r in rows {
                    let cells: Vec<String> = r.iter().map(|c| c.replace('|', "\\|")).collect();
                    let _ = writeln!(md, "| {} |", cells.join(" | "));
                }
                md.push('\n');
            }
            Block::Figure(path, caption) => {
                let rel = path.strip_prefix(out).unwrap_or(path);
                let _ = writeln!(md, "![{caption}]({})\n", rel.display());
            }
        }
    }
    md
}

fn html(doc: &[Block], title: &str) -> String {
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title>\n<style>\
         body{{font-family:DejaVu Sans,Helvetica,Arial,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}}\
         table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #ccc;padding:3px 8px;text-align:left;vertical-align:top}}\
         th{{background:#f0f0f0}}code{{background:#f4f4f4;padding:0 3px}}figure{{margin:1.5em 0}}\
         figure svg,figure img{{max-width:100%;height:auto;border:1px solid #eee}}figcaption{{color:#555}}\
         </style></head><body>\n",
        escape(title)
    );
    for b in doc {
        match b {
            Block::Heading(l, t) => {
                let _ = writeln!(h, "<h{l}>{}</h{l}>", inline_html(t));
            }
            Block::Para(t) => {
                let _ = writeln!(h, "<p>{}</p>", inline_html(t));
            }
            Block::List(items) => {
                h.push_str("<ul>");
                for i in items {
                    let _ = write!(h, "<li>{}</li>", inline_html(i));
                }
                h.push_str("</ul>\n");
            }
            Block::Table(head, rows) => {
                h.push_str("<table><tr>");
                for c in head {
                    let _ = write!(h, "<th>{}</th>", inline_html(c));
                }
                h.push_str("</tr>\n");
                for r in rows {
                    h.push_str("<tr>");
                    for c in r {
                        let _ = write!(h, "<td>{}</td>", inline_html(c));
                    }
                    h.push_str("</tr>\n");
                }
                h.push_str("</table>\n");
            }
            Block::Figure(png, caption) => {
                // SVG inline where there is one (sharp at any zoom), else the PNG as data.
                let svg = png.with_extension("svg");
                h.push_str("<figure>");
                match std::fs::read_to_string(&svg) {
                    Ok(text) => {
                        let body = text.find("<svg").map_or(text.as_str(), |k| &text[k..]);
                        h.push_str(body);
                    }
                    Err(_) => {
                        if let Ok(bytes) = std::fs::read(png) {
                            let _ = write!(
                                h,
                                "<img alt=\"{}\" src=\"data:image/png;base64,{}\">",
                                escape(caption),
                                base64::engine::general_purpose::STANDARD.encode(bytes)
                            );
                        }
                    }
                }
                let _ = writeln!(
                    h,
                    "<figcaption>{}</figcaption></figure>",
                    inline_html(caption)
                );
            }
        }
    }
    h.push_str("</body></html>\n");
    h
}

/// The unit written after a swept value.
fn unit(p: Parameter) -> &'static str {
    match p {
        Parameter::PhaseDeg => "°",
        Parameter::ReadNoiseE | Parameter::DarkCurrentE => " e⁻",
        Parameter::GaussianSigmaPx | Parameter::DefocusRadiusPx | Parameter::MotionLengthPx => {
            " px"
        }
        Parameter::Brdf
        | Parameter::Rendering
        | Parameter::Response
        | Parameter::DistortionK1
        | Parameter::Detail => "",
    }
}

/// A method's name and form, short.
fn short(method: &str) -> String {
    let form = if is_paper_form(method) {
        "paper"
    } else {
        "variant"
    };
    format!("`{method}` ({form})")
}

fn sweep_document(res: &SweepResults, figures: &[PathBuf]) -> Vec<Block> {
    let sw = res.sweep;
    let p = sw.parameter;
    let mut doc = vec![Block::Heading(
        1,
        format!(
            "Sweep `{}` of `{}`{}",
            p.key(),
            res.spec.study.name,
            if res.quick { " (quick run)" } else { "" }
        ),
    )];
    if !res.spec.study.description.is_empty() {
        doc.push(Block::Para(res.spec.study.description.clone()));
    }
    let labels: Vec<&str> = super::sweep_results::distinct_values(res.points)
        .into_iter()
        .map(|(label, _)| label)
        .collect();
    let mut azimuths: Vec<String> = Vec::new();
    for pt in res.points {
        let a = format!("{}", pt.azimuth_deg);
        if !azimuths.contains(&a) {
            azimuths.push(a);
        }
    }
    let base = &res.points[0].plan;
    doc.push(Block::List(vec![
        format!("swept: `{}` = {}", p.key(), labels.join(", ")),
        format!("Sun azimuths: {}°", azimuths.join("°, ")),
        format!(
            "{} models in layers {}, views {}; {} points, {} images, {} rows",
            res.models,
            res.layers
                .iter()
                .map(|l| l.to_string())
                .collect::<Vec<_>>()
                .join(", "),
            res.views
                .iter()
                .map(|v| v.to_string())
                .collect::<Vec<_>>()
                .join(", "),
            res.points.len(),
            res.points.len() * res.models * res.views.len(),
            res.rows.len()
        ),
        format!(
            "images {}², {}, {}-bit; methods {}",
            base.resolution,
            sampling_line(base),
            base.bits,
            res.methods
                .iter()
                .map(|m| short(m))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        format!(
            "usable: at least 90 % of the images (models × views{}) give a CEE within {} % of \
             the apparent radius (refusals count as unusable)",
            if azimuths.len() > 1 {
                " × azimuths"
            } else {
                ""
            },
            100.0 * sw.usable_rel
        ),
    ]));
    doc.push(Block::Heading(
        2,
        "Where each method stops being usable".into(),
    ));
    let mut head = vec!["method".to_string()];
    let mut groups: Vec<Option<u8>> = res.layers.iter().map(|&l| Some(l)).collect();
    groups.push(None);
    for g in &groups {
        head.push(g.map_or("all layers".into(), |l| format!("layer {l}")));
    }
    let rows: Vec<Vec<String>> = res
        .methods
        .iter()
        .map(|m| {
            let mut r = vec![short(m)];
            for g in &groups {
                r.push(
                    res.usable
                        .iter()
                        .find(|u| &u.method == m && u.layer == *g)
                        .map_or("–".into(), |u| u.verdict(unit(p))),
                );
            }
            r
        })
        .collect();
    doc.push(Block::Table(head, rows));
    doc.push(Block::Heading(
        2,
        "Median CEE, % of the apparent radius (all layers; 90th percentile in brackets)".into(),
    ));
    let mut head = vec!["method".to_string()];
    head.extend(labels.iter().map(|l| format!("{l}{}", unit(p))));
    let rows: Vec<Vec<String>> = res
        .methods
        .iter()
        .map(|m| {
            let mut r = vec![short(m)];
            for l in &labels {
                let cell = res
                    .summary
                    .iter()
                    .find(|s| &s.method == m && s.layer.is_none() && s.value_label == *l);
                r.push(cell.map_or("–".into(), |s| {
                    format!(
                        "{} ({}){}",
                        pct(s.median_rel),
                        pct(s.p90_rel),
                        if s.estimates < s.images {
                            format!(", {} refused", s.images - s.estimates)
                        } else {
                            String::new()
                        }
                    )
                }));
            }
            r
        })
        .collect();
    doc.push(Block::Table(head, rows));
    if labels.len() > 1 {
        doc.push(Block::Heading(
            2,
            format!(
                "How far each value moves the estimates from those at {}{}, image by image \
                 (px: median |ΔCEE| / largest |ΔCEE| / largest distance between the estimates)",
                labels[0],
                unit(p)
            ),
        ));
        let mut head = vec!["method".to_string()];
        head.extend(labels[1..].iter().map(|l| format!("{l}{}", unit(p))));
        let rows: Vec<Vec<String>> = res
            .methods
            .iter()
            .map(|m| {
                let mut r = vec![short(m)];
                for l in &labels[1..] {
                    let cell = res
                        .shifts
                        .iter()
                        .find(|s| &s.method == m && s.value_label == *l);
                    r.push(cell.map_or("–".into(), |s| {
                        format!(
                            "{} / {} / {}{}",
                            px3(s.median_cee_change_px),
                            px3(s.max_cee_change_px),
                            px3(s.max_move_px),
                            if s.refusals_changed > 0 {
                                format!(", {} refusals changed", s.refusals_changed)
                            } else {
                                String::new()
                            }
                        )
                    }));
                }
                r
            })
            .collect();
        doc.push(Block::Table(head, rows));
    }
    for f in figures
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "png"))
    {
        doc.push(Block::Figure(
            f.clone(),
            format!("CEE against {} per method and layer", p.key()),
        ));
    }
    push_failures_and_time(&mut doc, "Failed images", res.failures, &res.timings);
    doc
}

/// Writes a sweep's `report.md` and `report.html` into `out`.
pub fn write_sweep(out: &Path, res: &SweepResults, figures: &[PathBuf]) -> Result<()> {
    let doc = sweep_document(res, figures);
    atomic_write::text(&out.join("report.md"), &markdown(&doc, out))?;
    atomic_write::text(
        &out.join("report.html"),
        &html(
            &doc,
            &format!(
                "shapecube sweep {} of {}",
                res.sweep.parameter.key(),
                res.spec.study.name
            ),
        ),
    )
}

/// Writes `report.md` and `report.html` into `out`.
pub fn write(out: &Path, res: &StudyResults, figures: &[PathBuf]) -> Result<()> {
    let doc = document(res, figures);
    atomic_write::text(&out.join("report.md"), &markdown(&doc, out))?;
    atomic_write::text(
        &out.join("report.html"),
        &html(&doc, &format!("shapecube study {}", res.spec.study.name)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(keys: &str) -> RenderPlan {
        toml::from_str(&format!(
            "brdf = {{ model = \"lambert\", albedo = 0.3 }}\nmax_bounces = 3\n{keys}"
        ))
        .unwrap()
    }

    #[test]
    fn the_sampling_line_names_the_options_that_change_how_samples_are_spent() {
        let horizon = "first bounces drawn from the BRDF and toward each facet's horizon";
        assert_eq!(
            sampling_line(&plan("spp = 64")),
            format!("64 samples per pixel, 3 lit path vertices, {horizon}")
        );
        assert_eq!(
            sampling_line(&plan(
                "spp = 8\nindirect_fraction = 0.5\nindirect_filter_px = 4"
            )),
            format!(
                "8 samples per pixel, 3 lit path vertices, {horizon}, interreflection from 0.5 \
                 of the samples, interreflection filtered over 4 px"
            )
        );
    }
}
