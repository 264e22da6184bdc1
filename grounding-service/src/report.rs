//! The evaluation report: accuracy by training fraction (Figure 9a), runtime by object count
//! (Table 4), search-space sizes (Figure 9b), as markdown with SVG plots.

use std::fmt::Write;

use crate::eval::SplitResult;
use crate::eval::curve::CurvePoint;
use crate::eval::permute::PermutationRow;
use crate::eval::phrasing::PhrasingResult;
use crate::model::ModelKind;

/// A hand-written set grounded by one reader.
#[derive(Debug, Clone, PartialEq)]
pub struct HumanRow {
    pub set: String,
    pub reader: String,
    pub right: usize,
    pub total: usize,
}

/// The report's sections beyond the random splits.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Sections {
    pub curve: Vec<CurvePoint>,
    pub phrasing: Vec<PhrasingResult>,
    /// Instructions the phrasing split trained on.
    pub phrasing_trained: usize,
    pub human: Vec<HumanRow>,
    pub permutation: Vec<PermutationRow>,
}

fn pct(x: f64) -> String {
    format!("{:.1} %", 100.0 * x)
}

/// The hand-written sets, rules and the shipped models side by side.
fn human_section(out: &mut String, rows: &[HumanRow]) {
    let _ = writeln!(
        out,
        "## Hand-written sets, rules against the learned models

Whole utterances grounded through the live path (`grounding-service check`: parse, ground, answer), the DCG and ADCG as shipped (trained on the whole synthetic corpus; none of these sentences is in it). *operators*: commands written as operators write them, by people who had not read the lexicon; *handwritten*: the project's own phrasing; *constructs*: one or two per construct.\n"
    );
    let _ = writeln!(out, "| set | rules | DCG | ADCG |\n|---|---|---|---|");
    let mut sets: Vec<&str> = rows.iter().map(|r| r.set.as_str()).collect();
    sets.dedup();
    for set in sets {
        let cell = |reader: &str| {
            rows.iter()
                .find(|r| r.set == set && r.reader == reader)
                .map_or("–".to_string(), |r| {
                    format!(
                        "{}/{} ({:.1} %)",
                        r.right,
                        r.total,
                        100.0 * r.right as f64 / r.total.max(1) as f64
                    )
                })
        };
        let _ = writeln!(
            out,
            "| {set} | {} | {} | {} |",
            cell("rules"),
            cell("dcg"),
            cell("adcg")
        );
    }
    let _ = writeln!(out);
}

/// Accuracy by training-set size.
fn curve_section(out: &mut String, points: &[CurvePoint]) {
    let tested = points.first().map_or(0, |p| p.tested);
    let _ = writeln!(
        out,
        "## Learning curve

One shuffle of the corpus; the same {tested} held-out instructions for every point; the models trained on the first *n* of the other 80 %.\n"
    );
    let _ = writeln!(
        out,
        "| training instructions | DCG root | DCG complete | ADCG root | ADCG complete |\n|---|---|---|---|---|"
    );
    let mut counts: Vec<usize> = points.iter().map(|p| p.count).collect();
    counts.dedup();
    for count in counts {
        let at = |kind| points.iter().find(|p| p.kind == kind && p.count == count);
        let (Some(d), Some(a)) = (at(ModelKind::Dcg), at(ModelKind::Adcg)) else {
            continue;
        };
        let _ = writeln!(
            out,
            "| {count} | {} | {} | {} | {} |",
            pct(d.root),
            pct(d.complete),
            pct(a.root),
            pct(a.complete)
        );
    }
    let _ = writeln!(out);
}

/// Accuracy on phrasings never trained on.
fn phrasing_section(out: &mut String, results: &[PhrasingResult], trained: usize) {
    let _ = writeln!(
        out,
        "## Phrasing held out

The models trained on the {trained} instructions that use none of the phrasings below (`grounding-service/data/corpus/held-out-phrasings.toml`) and tested on those that use each. A word the lexicon gives the sense of a trained word (\"nearest\" and \"closest\" are both *nearest*) is reached through the lexicon; a construction (a side after the noun) has to be reached by the features. *tested*: of the held-out instructions, those today's parser reads as annotated.\n"
    );
    let _ = writeln!(
        out,
        "| held out | trained on instead | tested | DCG root | DCG complete | ADCG root | ADCG complete |\n|---|---|---|---|---|---|---|"
    );
    for a in results.iter().filter(|r| r.kind == ModelKind::Adcg) {
        let Some(d) = results
            .iter()
            .find(|r| r.kind == ModelKind::Dcg && r.name == a.name)
        else {
            continue;
        };
        let name = if a.seen.is_empty() {
            format!("**{}**", a.name)
        } else {
            a.name.clone()
        };
        let _ = writeln!(
            out,
            "| {name} | {} | {}/{} | {} | {} | {} | {} |",
            a.seen,
            a.tested,
            a.held_out,
            pct(d.root),
            pct(d.complete),
            pct(a.root),
            pct(a.complete)
        );
    }
    let _ = writeln!(out);
}

fn permutation_section(out: &mut String, rows: &[PermutationRow]) {
    let _ = writeln!(
        out,
        "## Permutation test

Each model trained on 80 % of the corpus, then tested on the held-out instructions twice: as trained, and with the meanings of the words it learned to cross with an observation swapped in a cycle (\"leftmost\" given the weights learned for another such word; `grounding-service/src/eval/permute.rs`). If the models knew the answers from anything but the words (a rule's pick, the phrase's shape), the swap would not matter. The rule reader reads no weights, so the swap cannot change it; on this corpus it is right by construction (the generator keeps only instructions the rules read as intended).\n"
    );
    let _ = writeln!(
        out,
        "| model | words swapped | tested | root intact | root swapped | complete intact | complete swapped |\n|---|---|---|---|---|---|---|"
    );
    for r in rows {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {} |",
            r.kind.name(),
            r.words,
            r.tested,
            pct(r.intact_root),
            pct(r.permuted_root),
            pct(r.intact_complete),
            pct(r.permuted_complete)
        );
    }
    let _ = writeln!(out);
}

fn mean_sd(values: &[f64]) -> (f64, f64) {
    if values.is_empty() {
        return (0.0, 0.0);
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n.max(1.0);
    (mean, var.sqrt())
}

fn fractions(results: &[SplitResult]) -> Vec<f64> {
    let mut f: Vec<f64> = results.iter().map(|r| r.fraction).collect();
    f.sort_by(|a, b| a.total_cmp(b));
    f.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    f
}

fn of(results: &[SplitResult], kind: ModelKind, fraction: f64) -> Vec<&SplitResult> {
    results
        .iter()
        .filter(|r| r.kind == kind && (r.fraction - fraction).abs() < 1e-9)
        .collect()
}

/// Mean and standard deviation.
pub type MeanSd = (f64, f64);

/// A plotted line: label, colour, points.
pub type Series<'a> = (&'a str, &'a str, Vec<(f64, f64)>);

/// Accuracy per fraction: `(fraction, root, complete)`.
pub fn accuracy(results: &[SplitResult], kind: ModelKind) -> Vec<(f64, MeanSd, MeanSd)> {
    fractions(results)
        .into_iter()
        .map(|f| {
            let runs = of(results, kind, f);
            let root: Vec<f64> = runs.iter().map(|r| r.root_accuracy()).collect();
            let complete: Vec<f64> = runs.iter().map(|r| r.complete_accuracy()).collect();
            (f, mean_sd(&root), mean_sd(&complete))
        })
        .collect()
}

/// Per bin of ten objects: `(bin, instructions, worlds, DCG s, ADCG s, complete, DCG searched, ADCG searched)`.
type BinRow = (usize, usize, usize, f64, f64, f64, f64, f64);

pub fn bins(results: &[SplitResult], fraction: f64) -> Vec<BinRow> {
    let mut rows = Vec::new();
    for bin in 0..10 {
        let in_bin = |kind| -> Vec<&crate::eval::Trial> {
            of(results, kind, fraction)
                .into_iter()
                .flat_map(|r| r.trials.iter())
                .filter(|t| t.objects / 10 == bin)
                .collect()
        };
        let (d, a) = (in_bin(ModelKind::Dcg), in_bin(ModelKind::Adcg));
        let mut worlds: Vec<usize> = a.iter().map(|t| t.world).collect();
        worlds.sort_unstable();
        worlds.dedup();
        let avg = |v: &[&crate::eval::Trial], f: &dyn Fn(&crate::eval::Trial) -> f64| {
            if v.is_empty() {
                0.0
            } else {
                v.iter().map(|t| f(t)).sum::<f64>() / v.len() as f64
            }
        };
        rows.push((
            bin,
            a.len(),
            worlds.len(),
            avg(&d, &|t| t.seconds),
            avg(&a, &|t| t.seconds),
            avg(&a, &|t| t.complete_space as f64),
            avg(&d, &|t| t.searched as f64),
            avg(&a, &|t| t.searched as f64),
        ));
    }
    rows
}

pub fn markdown(
    results: &[SplitResult],
    sections: &Sections,
    splits: usize,
    command: &str,
) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "# Grounding evaluation\n");
    let _ = writeln!(
        out,
        "Produced by `{command}` (release build, 2 cores). Corpus: `grounding-service/data/corpus` (docs/corpus.md). {splits} random splits per training fraction; accuracy on the held-out instructions (at most 200 per split): *root* = the root phrase's grounding is exactly right, *complete* = every phrase's is.\n"
    );
    let _ = writeln!(out, "## Accuracy (paper Figure 9a)\n");
    let _ = writeln!(
        out,
        "| training | DCG root | DCG complete | ADCG root | ADCG complete |\n|---|---|---|---|---|"
    );
    let (d, a) = (
        accuracy(results, ModelKind::Dcg),
        accuracy(results, ModelKind::Adcg),
    );
    for ((f, dr, dc), (_, ar, ac)) in d.iter().zip(&a) {
        let pct = |(m, s): (f64, f64)| format!("{:.1} ± {:.1} %", 100.0 * m, 100.0 * s);
        let _ = writeln!(
            out,
            "| {:.0} % | {} | {} | {} | {} |",
            100.0 * f,
            pct(*dr),
            pct(*dc),
            pct(*ar),
            pct(*ac)
        );
    }
    let _ = writeln!(out, "\n![accuracy](grounding-accuracy.svg)\n");
    human_section(&mut out, &sections.human);
    curve_section(&mut out, &sections.curve);
    phrasing_section(&mut out, &sections.phrasing, sections.phrasing_trained);
    permutation_section(&mut out, &sections.permutation);
    let top = fractions(results).last().copied().unwrap_or(0.8);
    let _ = writeln!(
        out,
        "## Runtime by object count (paper Table 4), training on {:.0} %\n",
        100.0 * top
    );
    let _ = writeln!(
        out,
        "| objects | trials (all splits) | worlds | DCG (s) | ADCG (s) |\n|---|---|---|---|---|"
    );
    let rows = bins(results, top);
    for (bin, n, w, ds, as_, ..) in &rows {
        let _ = writeln!(
            out,
            "| {}–{} | {n} | {w} | {ds:.5} | {as_:.5} |",
            bin * 10,
            bin * 10 + 9
        );
    }
    let _ = writeln!(
        out,
        "\nThe paper's Table 4, on its hardware: 0.46 s (ADCG) for 0–9 objects, 4.1 s for 90–99.\n"
    );
    let _ = writeln!(out, "## Search space (paper Figure 9b)\n");
    let _ = writeln!(
        out,
        "Symbols evaluated per instruction, summed over its phrases and beam combinations; *complete* is the complete space times the phrases.\n"
    );
    let _ = writeln!(
        out,
        "| objects | complete | DCG searched | ADCG searched |\n|---|---|---|---|"
    );
    for (bin, _, _, _, _, c, ds, as_) in &rows {
        let _ = writeln!(
            out,
            "| {}–{} | {c:.0} | {ds:.0} | {as_:.0} |",
            bin * 10,
            bin * 10 + 9
        );
    }
    let _ = writeln!(out, "\n![search space](grounding-search-space.svg)\n");
    let train = |kind| {
        let t: Vec<f64> = results
            .iter()
            .filter(|r| r.kind == kind)
            .map(|r| r.train_seconds)
            .collect();
        mean_sd(&t)
    };
    let (dt, at) = (train(ModelKind::Dcg), train(ModelKind::Adcg));
    let _ = writeln!(
        out,
        "## Training\n\nL-BFGS on the pooled factors: DCG {:.1} ± {:.1} s, ADCG {:.1} ± {:.1} s per training run.",
        dt.0, dt.1, at.0, at.1
    );
    out
}

/// A line plot: `series` of `(label, colour, points)` in data coordinates.
pub fn svg(title: &str, x_label: &str, y_label: &str, series: &[Series], y_max: f64) -> String {
    let (w, h, m) = (640.0, 400.0, 60.0);
    let x_max = series
        .iter()
        .flat_map(|s| s.2.iter().map(|p| p.0))
        .fold(0.0f64, f64::max)
        .max(1e-9);
    let x_min = series
        .iter()
        .flat_map(|s| s.2.iter().map(|p| p.0))
        .fold(f64::INFINITY, f64::min)
        .min(x_max);
    let sx = |x: f64| m + (x - x_min) / (x_max - x_min).max(1e-9) * (w - 2.0 * m);
    let sy = |y: f64| h - m - y / y_max.max(1e-9) * (h - 2.0 * m);
    let mut out = format!(
        "<svg xmlns='http://www.w3.org/2000/svg' width='{w}' height='{h}' font-family='sans-serif' font-size='12'>\n<rect width='100%' height='100%' fill='white'/>\n"
    );
    let _ = writeln!(
        out,
        "<text x='{}' y='24' text-anchor='middle' font-size='15'>{title}</text>",
        w / 2.0
    );
    let _ = writeln!(
        out,
        "<line x1='{m}' y1='{}' x2='{}' y2='{}' stroke='black'/><line x1='{m}' y1='{m}' x2='{m}' y2='{}' stroke='black'/>",
        h - m,
        w - m,
        h - m,
        h - m
    );
    let _ = writeln!(
        out,
        "<text x='{}' y='{}' text-anchor='middle'>{x_label}</text>",
        w / 2.0,
        h - 20.0
    );
    let _ = writeln!(
        out,
        "<text x='16' y='{}' transform='rotate(-90 16 {})' text-anchor='middle'>{y_label}</text>",
        h / 2.0,
        h / 2.0
    );
    for k in 0..=4 {
        let y = y_max * k as f64 / 4.0;
        let _ = writeln!(
            out,
            "<text x='{}' y='{}' text-anchor='end'>{}</text>",
            m - 6.0,
            sy(y) + 4.0,
            if y_max > 1000.0 {
                format!("{:.0}", y)
            } else {
                format!("{:.2}", y)
            }
        );
    }
    for (i, (label, colour, points)) in series.iter().enumerate() {
        let path: Vec<String> = points
            .iter()
            .map(|(x, y)| format!("{:.1},{:.1}", sx(*x), sy(*y)))
            .collect();
        let _ = writeln!(
            out,
            "<polyline fill='none' stroke='{colour}' stroke-width='2' points='{}'/>",
            path.join(" ")
        );
        for (x, y) in points {
            let _ = writeln!(
                out,
                "<circle cx='{:.1}' cy='{:.1}' r='3' fill='{colour}'/>",
                sx(*x),
                sy(*y)
            );
        }
        let _ = writeln!(
            out,
            "<text x='{}' y='{}' fill='{colour}'>{label}</text>",
            w - m - 150.0,
            m + 16.0 * i as f64
        );
    }
    for (x, _) in series.first().map(|s| s.2.clone()).unwrap_or_default() {
        let _ = writeln!(
            out,
            "<text x='{:.1}' y='{}' text-anchor='middle'>{}</text>",
            sx(x),
            h - m + 16.0,
            if x <= 1.0 {
                format!("{:.0}%", 100.0 * x)
            } else {
                format!("{x:.0}")
            }
        );
    }
    out.push_str("</svg>\n");
    out
}

/// The two plots of the report.
pub fn plots(results: &[SplitResult]) -> (String, String) {
    let acc = |kind, complete: bool| {
        accuracy(results, kind)
            .into_iter()
            .map(|(f, r, c)| (f, if complete { c.0 } else { r.0 }))
            .collect::<Vec<_>>()
    };
    let accuracy_svg = svg(
        "Accuracy on held-out instructions",
        "training fraction",
        "accuracy",
        &[
            ("DCG root", "#1f77b4", acc(ModelKind::Dcg, false)),
            ("DCG complete", "#aec7e8", acc(ModelKind::Dcg, true)),
            ("ADCG root", "#d62728", acc(ModelKind::Adcg, false)),
            ("ADCG complete", "#ff9896", acc(ModelKind::Adcg, true)),
        ],
        1.0,
    );
    let top = fractions(results).last().copied().unwrap_or(0.8);
    let rows = bins(results, top);
    let pts = |f: &dyn Fn(&BinRow) -> f64| {
        rows.iter()
            .filter(|r| r.1 > 0)
            .map(|r| (r.0 as f64 * 10.0 + 5.0, f(r)))
            .collect::<Vec<_>>()
    };
    let max = rows.iter().map(|r| r.5).fold(1.0, f64::max);
    let space_svg = svg(
        "Symbols searched per instruction",
        "objects in the world",
        "symbols",
        &[
            ("complete", "#7f7f7f", pts(&|r| r.5)),
            ("DCG searched", "#1f77b4", pts(&|r| r.6)),
            ("ADCG searched", "#d62728", pts(&|r| r.7)),
        ],
        max * 1.05,
    );
    (accuracy_svg, space_svg)
}
