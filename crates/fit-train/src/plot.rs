//! Plots as PNGs, drawn with `plotters` into an RGB image (its bitmap backend, with DejaVu Sans
//! embedded from the `dejavu` crate, so it needs no window, GPU or system font): the training
//! curves (the loss terms on a log scale, validation MA / PA per epoch) and the paper's Fig.
//! 3(a) (MA and PA against the training negatives m2, with and without the decoder's
//! self-attention, over seeds) and Fig. 3(b) (validation PA by the missing part's class, per
//! epoch).

use std::path::Path;
use std::sync::Once;

use image::RgbImage;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::{Error, Result};
use crate::eval::tables::{SeedRow, mean_std};
use crate::train::run_log::EpochRow;

const W: u32 = 1100;
const H: u32 = 440;
/// The series' colours (matplotlib's first ones after black).
const COLOURS: [RGBColor; 8] = [
    RGBColor(0, 0, 0),
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
];
const FONT: &str = "sans-serif";

/// Registers the embedded font once per process (plotters looks fonts up by family name).
fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular())
            .unwrap_or_else(|_| unreachable!("the dejavu crate's DejaVu Sans parses"));
    });
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
/// What a drawing step returns: plotters' errors as their message.
type Drawn = std::result::Result<(), String>;

/// Draws `draw` on a white `W` × `H` canvas and returns it as an image; plotters' errors (a
/// bitmap backend only fails on bad coordinates) become a message.
fn canvas(draw: impl FnOnce(&Area) -> Drawn) -> std::result::Result<RgbImage, String> {
    register_font();
    let mut buf = vec![255u8; (W * H * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (W, H)).into_drawing_area();
        draw(&root)?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(RgbImage::from_raw(W, H, buf).expect("the buffer holds W × H RGB pixels"))
}

/// The range of `values` (finite ones; `fallback` when there are none), widened to a span.
fn span(values: impl Iterator<Item = f64>, fallback: (f64, f64)) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    match (lo.is_finite(), hi > lo) {
        (true, true) => (lo, hi),
        (true, false) => (lo - 0.5, lo + 0.5),
        _ => fallback,
    }
}

/// One line series with its legend entry.
fn line_series<'a, DB: DrawingBackend + 'a, CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<'a, DB, CT>,
    points: Vec<(f64, f64)>,
    colour: RGBColor,
    label: &str,
) -> Drawn {
    chart
        .draw_series(LineSeries::new(points, colour.stroke_width(2)))
        .map_err(|e| e.to_string())?
        .label(label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2)));
    Ok(())
}

type Linear =
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>;

/// A panel of a metric against `xs` (y from 0 to 1), with its grid and axis labels drawn.
fn metric_panel<'a, 'b>(
    area: &'a Area<'b>,
    title: &str,
    xs: std::ops::Range<f64>,
    x_desc: &str,
) -> std::result::Result<ChartContext<'a, BitMapBackend<'b>, Linear>, String> {
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 18))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(48)
        .build_cartesian_2d(xs, 0.0..1.0)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .label_style((FONT, 13))
        .light_line_style(RGBColor(238, 238, 238))
        .x_label_formatter(&|x| format!("{x:.0}"))
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(chart)
}

/// Draws the legend of the chart's labelled series at `position`.
fn legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
) -> Drawn {
    chart
        .configure_series_labels()
        .label_font((FONT, 13))
        .position(position)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| e.to_string())
}

/// Renders the curves of `rows`.
pub fn render(rows: &[EpochRow]) -> std::result::Result<RgbImage, String> {
    type Term = (&'static str, fn(&EpochRow) -> f64);
    let terms: [Term; 8] = [
        ("total", |r| r.loss.total),
        ("L_c", |r| r.loss.classification),
        ("L_t", |r| r.loss.translation),
        ("L_r", |r| r.loss.rotation),
        ("L_s", |r| r.loss.shape),
        ("L_sym", |r| r.loss.symmetry),
        ("L_rank", |r| r.loss.ranking),
        ("L_R", |r| r.loss.rotation_matrix),
    ];
    let epochs = span(rows.iter().map(|r| r.epoch as f64), (0.0, 1.0));
    let positive = |v: &f64| *v > 0.0 && v.is_finite();
    let (lo, hi) = span(
        rows.iter()
            .flat_map(|r| terms.iter().map(move |(_, f)| f(r)))
            .filter(positive)
            .map(f64::log10),
        (-3.0, 1.0),
    );
    let logs = 10f64.powf(lo.floor())..10f64.powf(hi.ceil().max(lo.floor() + 1.0));
    canvas(|root| {
        let (left, right) = root.split_horizontally(W / 2);
        let mut chart = ChartBuilder::on(&left)
            .caption("training loss", (FONT, 18))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(56)
            .build_cartesian_2d(epochs.0..epochs.1, logs.clone().log_scale())
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("epoch")
            .label_style((FONT, 13))
            .light_line_style(RGBColor(238, 238, 238))
            .x_label_formatter(&|e| format!("{e:.0}"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()
            .map_err(|e| e.to_string())?;
        for (i, (name, f)) in terms.iter().enumerate() {
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .map(|r| (r.epoch as f64, f(r)))
                .filter(|(_, v)| positive(v))
                .collect();
            line_series(&mut chart, pts, COLOURS[i], name)?;
        }
        legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        let mut chart = metric_panel(
            &right,
            "validation (k = 1, original)",
            epochs.0..epochs.1,
            "epoch",
        )?;
        let finite = |pts: Vec<(f64, f64)>| pts.into_iter().filter(|p| p.1.is_finite()).collect();
        line_series(
            &mut chart,
            finite(rows.iter().map(|r| (r.epoch as f64, r.val.ma)).collect()),
            COLOURS[1],
            "MA",
        )?;
        line_series(
            &mut chart,
            finite(rows.iter().map(|r| (r.epoch as f64, r.val.pa)).collect()),
            COLOURS[2],
            "PA",
        )?;
        legend(&mut chart, SeriesLabelPosition::LowerRight)
    })
}

/// Fig. 3(b)'s series over runs (seeds): for each class, in order of first appearance,
/// `(epoch, (mean, std))` over the runs that logged the class at that epoch, in epoch order.
pub fn fig3b_series(runs: &[Vec<EpochRow>]) -> Vec<(String, Series)> {
    let all: Vec<EpochRow> = runs.iter().flatten().cloned().collect();
    let classes = crate::train::run_log::classes_of(&all);
    let mut epochs: Vec<usize> = all.iter().map(|r| r.epoch).collect();
    epochs.sort_unstable();
    epochs.dedup();
    classes
        .iter()
        .map(|class| {
            let pts = epochs
                .iter()
                .filter_map(|&e| {
                    let vals: Vec<f64> = runs
                        .iter()
                        .filter_map(|run| {
                            let row = run.iter().find(|r| r.epoch == e)?;
                            let (_, pa) = row.pa_by_class.iter().find(|(c, _)| c == class)?;
                            Some(*pa)
                        })
                        .collect();
                    (!vals.is_empty()).then(|| (e as f64, mean_std(&vals)))
                })
                .collect();
            (class.to_string(), pts)
        })
        .collect()
}

/// Renders the paper's Fig. 3(b) from one run's rows or several runs' (seeds): validation PA
/// per epoch by the semantic class of the missing part (k = 1 samples), one line per class,
/// the mean over the runs with a band of ± one standard deviation when there are several.
pub fn render_fig3b(runs: &[Vec<EpochRow>]) -> std::result::Result<RgbImage, String> {
    let series = fig3b_series(runs);
    let epochs = span(runs.iter().flatten().map(|r| r.epoch as f64), (0.0, 1.0));
    let title = match runs.len() {
        1 => "PA by the missing part's class during training (validation, k = 1)".to_string(),
        n => format!(
            "PA by the missing part's class during training (validation, k = 1; mean ± std, {n} seeds)"
        ),
    };
    canvas(|root| {
        let mut chart = metric_panel(root, &title, epochs.0..epochs.1, "epoch")?;
        for (i, (class, pts)) in series.iter().enumerate() {
            let c = COLOURS[(1 + i) % COLOURS.len()];
            if pts.iter().any(|(_, (_, d))| *d > 0.0) {
                let band: Vec<(f64, f64)> = pts
                    .iter()
                    .map(|&(x, (m, d))| (x, m + d))
                    .chain(pts.iter().rev().map(|&(x, (m, d))| (x, m - d)))
                    .collect();
                chart
                    .draw_series(std::iter::once(Polygon::new(band, c.mix(0.15).filled())))
                    .map_err(|e| e.to_string())?;
            }
            line_series(
                &mut chart,
                pts.iter().map(|&(x, (m, _))| (x, m)).collect(),
                c,
                class,
            )?;
        }
        legend(&mut chart, SeriesLabelPosition::LowerRight)
    })
}

/// Writes [`render_fig3b`] of `runs` to `path` as a PNG, atomically.
pub fn write_fig3b_png(runs: &[Vec<EpochRow>], path: &Path) -> Result<()> {
    write_image(
        &render_fig3b(runs).map_err(|e| Error::input(path, e))?,
        path,
    )
}

/// `fit-eval fig3b`: reads each run's `metrics.csv`, draws Fig. 3(b) over them (mean ± std)
/// into `out` and returns a Markdown table of each class's PA at each run's last epoch, mean ±
/// sample std over the runs. A run without the per-class columns is an error naming it.
pub fn fig3b_report(runs: &[std::path::PathBuf], out: &Path) -> Result<String> {
    let mut all = Vec::new();
    for run in runs {
        let csv = run.join("metrics.csv");
        if !csv.is_file() {
            return Err(Error::input(
                &csv,
                "not found (not a fit-train run folder?)",
            ));
        }
        let rows = crate::train::run_log::read_rows(&csv, usize::MAX);
        if !rows.iter().any(|r| !r.pa_by_class.is_empty()) {
            return Err(Error::input(
                &csv,
                "no per-class PA columns (val_pa.CLASS): trained before they were logged",
            ));
        }
        all.push(rows);
    }
    write_fig3b_png(&all, out)?;
    let mut text = format!(
        "| class | PA at the last epoch, mean ± std over {} run(s) | each run |\n|---|---|---|\n",
        all.len()
    );
    let last: Vec<&EpochRow> = all.iter().filter_map(|r| r.last()).collect();
    for (class, _) in fig3b_series(&all) {
        let vals: Vec<f64> = last
            .iter()
            .filter_map(|r| r.pa_by_class.iter().find(|(c, _)| *c == class).map(|p| p.1))
            .collect();
        let (m, d) = mean_std(&vals);
        let each: Vec<String> = vals.iter().map(|v| format!("{:.1}", 100.0 * v)).collect();
        text.push_str(&format!(
            "| {class} | {:.1} ± {:.1} | {} |\n",
            100.0 * m,
            100.0 * d,
            each.join(" / ")
        ));
    }
    Ok(text)
}

/// Writes the curves of `rows` to `path` as a PNG, atomically.
pub fn write_png(rows: &[EpochRow], path: &Path) -> Result<()> {
    write_image(&render(rows).map_err(|e| Error::input(path, e))?, path)
}

fn write_image(img: &RgbImage, path: &Path) -> Result<()> {
    let bytes = fit_render::png_bytes(img).map_err(|e| Error::input(path, e))?;
    fit_data::io::write_atomic(path, |w| w.write_all(&bytes))?;
    Ok(())
}

/// A Fig. 3(a) variant's name (`scripts/table.sh 3a`): `self-attn-m2-N` → `(true, N)`,
/// `no-self-attn-m2-N` → `(false, N)`; other names are not in the figure.
fn fig3a_variant(name: &str) -> Option<(bool, f64)> {
    let (with, m2) = match name.strip_prefix("no-") {
        Some(rest) => (false, rest.strip_prefix("self-attn-m2-")?),
        None => (true, name.strip_prefix("self-attn-m2-")?),
    };
    m2.parse::<u32>().ok().map(|m| (with, m as f64))
}

/// The series of Fig. 3(a): for each toolkit and each decoder (with / without self-attention),
/// `(m2, (mean, std))` of `metric` (an index into [`SeedRow::metrics`]: 0 = MA, 3 = PA) at
/// k = 1, in order of m2.
type Series = Vec<(f64, (f64, f64))>;

fn fig3a_series(rows: &[SeedRow], metric: usize) -> Vec<(String, bool, Series)> {
    let mut out: Vec<(String, bool, Series)> = Vec::new();
    for toolkit in ["original", "blended"] {
        for with in [true, false] {
            let mut pts: Series = rows
                .iter()
                .filter(|r| r.k == 1 && r.group == toolkit)
                .filter_map(|r| {
                    let (w, m2) = fig3a_variant(&r.variant)?;
                    (w == with).then_some((m2, r.metrics[metric]))
                })
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            if !pts.is_empty() {
                out.push((toolkit.to_string(), with, pts));
            }
        }
    }
    out
}

/// Renders the paper's Fig. 3(a) from `fit-eval --compare … --over-seeds` rows of `table.sh
/// 3a`: MA (left) and PA (right) at k = 1 against m2, one line per toolkit and decoder (with
/// self-attention, "w", and without, "wo"), each point the mean over seeds with a bar of ± one
/// standard deviation.
pub fn render_fig3a(rows: &[SeedRow]) -> std::result::Result<RgbImage, String> {
    let series = [fig3a_series(rows, 0), fig3a_series(rows, 3)];
    let (x0, x1) = span(
        series
            .iter()
            .flatten()
            .flat_map(|(_, _, p)| p.iter().map(|q| q.0)),
        (0.0, 1.0),
    );
    let xs = x0.min(0.0) - 1.0..x1.max(1.0) + 1.0;
    canvas(|root| {
        let (left, right) = root.split_horizontally(W / 2);
        for ((area, title), lines) in [(&left, "MA, k = 1"), (&right, "PA, k = 1")]
            .into_iter()
            .zip(&series)
        {
            let mut chart = metric_panel(area, title, xs.clone(), "m2 (training negatives)")?;
            for (j, (toolkit, with, pts)) in lines.iter().enumerate() {
                let c = COLOURS[1 + j % (COLOURS.len() - 1)];
                let shown: Vec<_> = pts.iter().filter(|(_, (m, _))| m.is_finite()).collect();
                let label = format!("{} {toolkit}", if *with { "w" } else { "wo" });
                line_series(
                    &mut chart,
                    shown.iter().map(|&&(x, (m, _))| (x, m)).collect(),
                    c,
                    &label,
                )?;
                // Bars side by side: each series a little off its m2, so they stay apart.
                let dx = 0.15 * j as f64 - 0.2;
                chart
                    .draw_series(shown.iter().map(|&&(x, (m, d))| {
                        ErrorBar::new_vertical(x + dx, m - d, m, m + d, c.filled(), 6)
                    }))
                    .map_err(|e| e.to_string())?;
            }
            legend(&mut chart, SeriesLabelPosition::LowerRight)?;
        }
        Ok(())
    })
}

/// Writes [`render_fig3a`] of `rows` to `path` as a PNG, atomically; an error when no row is
/// a Fig. 3(a) variant at k = 1 (an empty figure would say nothing).
pub fn write_fig3a_png(rows: &[SeedRow], path: &Path) -> Result<()> {
    if fig3a_series(rows, 0).is_empty() {
        return Err(Error::input(
            path,
            "no run is a Fig. 3(a) variant at k = 1 (self-attn-m2-N, no-self-attn-m2-N)"
                .to_string(),
        ));
    }
    write_image(
        &render_fig3a(rows).map_err(|e| Error::input(path, e))?,
        path,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(variant: &str, group: &str, ma: f64, pa: f64) -> SeedRow {
        SeedRow {
            variant: variant.into(),
            k: 1,
            group: group.into(),
            seeds: 3,
            proportion: 1.0,
            metrics: [
                (ma, 0.05),
                (0.001, 0.0),
                (0.01, 0.0),
                (pa, 0.05),
                (0.3, 0.0),
            ],
        }
    }

    #[test]
    fn fig3a_variants_are_read_from_table_3a_names() {
        assert_eq!(fig3a_variant("self-attn-m2-20"), Some((true, 20.0)));
        assert_eq!(fig3a_variant("no-self-attn-m2-0"), Some((false, 0.0)));
        assert_eq!(fig3a_variant("fit"), None);
        assert_eq!(fig3a_variant("no-self-attn-m2-x"), None);
    }

    #[test]
    fn fig3a_draws_each_mean_where_its_panel_maps_it() {
        let rows = vec![
            row("self-attn-m2-20", "original", 0.8, 0.5),
            row("self-attn-m2-0", "original", 0.9, 0.6),
            row("no-self-attn-m2-0", "original", 0.7, 0.4),
            row("no-self-attn-m2-20", "original", 0.6, 0.2),
            row("random", "original", 0.2, 0.0),
        ];
        let series = fig3a_series(&rows, 0);
        // Two lines (w, wo) on the original toolkit, in order of m2; `random` left out.
        assert_eq!(series.len(), 2);
        assert_eq!(
            series[0].2.iter().map(|p| p.0).collect::<Vec<_>>(),
            [0.0, 20.0]
        );
        assert_eq!(series[1].2[1].1, (0.6, 0.05));
        let img = render_fig3a(&rows).unwrap();
        // In the MA panel (the left half), the line with self-attention (MA 0.9, 0.8) lies
        // above the one without (0.7, 0.6): its pixels' median row is higher up.
        let median_row = |c: RGBColor| {
            let mut ys: Vec<u32> = (0..W / 2)
                .flat_map(|x| (0..H).map(move |y| (x, y)))
                .filter(|&(x, y)| img.get_pixel(x, y).0 == [c.0, c.1, c.2])
                .map(|(_, y)| y)
                .collect();
            assert!(ys.len() > 100, "{c:?}: {} pixels", ys.len());
            ys.sort_unstable();
            ys[ys.len() / 2]
        };
        let (with, without) = (median_row(COLOURS[1]), median_row(COLOURS[2]));
        assert!(with < without, "w at row {with}, wo at row {without}");
    }

    #[test]
    fn curves_draw_every_term_and_the_validation_metrics() {
        let rows: Vec<EpochRow> = (1..=5)
            .map(|epoch| EpochRow {
                epoch,
                loss: fit_model::loss::LossTerms {
                    total: 2.0 / epoch as f64,
                    classification: 0.5 / epoch as f64,
                    ..Default::default()
                },
                val: crate::eval::metrics::Summary {
                    ma: 0.1 * epoch as f64,
                    pa: 0.05 * epoch as f64,
                    ..Default::default()
                },
                seconds: 1.0,
                pa_by_class: vec![],
            })
            .collect();
        let img = render(&rows).unwrap();
        assert_eq!(img.dimensions(), (W, H));
        let count = |c: RGBColor, half: u32| {
            (half * W / 2..(half + 1) * W / 2)
                .flat_map(|x| (0..H).map(move |y| (x, y)))
                .filter(|&(x, y)| img.get_pixel(x, y).0 == [c.0, c.1, c.2])
                .count()
        };
        // The loss panel: the total (black) and L_c (blue); the validation panel: MA (blue)
        // and PA (red).
        assert!(count(COLOURS[1], 0) > 100 && count(COLOURS[1], 1) > 100);
        assert!(count(COLOURS[2], 1) > 100);
        assert!(
            count(COLOURS[3], 0) < 100,
            "L_t is zero: no line (its legend only)"
        );
    }

    fn class_row(epoch: usize, pa: &[(&str, f64)]) -> EpochRow {
        EpochRow {
            epoch,
            loss: Default::default(),
            val: Default::default(),
            seconds: 1.0,
            pa_by_class: pa.iter().map(|(c, v)| (c.to_string(), *v)).collect(),
        }
    }

    #[test]
    fn fig3b_series_are_the_mean_and_sample_std_over_the_runs_that_have_the_class() {
        let a = vec![
            class_row(1, &[("leg", 0.2)]),
            class_row(2, &[("leg", 0.4), ("arm", 0.5)]),
        ];
        let b = vec![class_row(1, &[("leg", 0.4)]), class_row(2, &[("leg", 0.8)])];
        let series = fig3b_series(&[a, b]);
        assert_eq!(series.len(), 2);
        let (class, leg) = &series[0];
        assert_eq!(class, "leg");
        assert_eq!(leg.len(), 2);
        // Epoch 1: 0.2 and 0.4 → mean 0.3, sample std √((0.01 + 0.01) / 1) = 0.1414….
        assert_eq!(leg[0].0, 1.0);
        assert!((leg[0].1.0 - 0.3).abs() < 1e-12);
        assert!((leg[0].1.1 - 0.02f64.sqrt()).abs() < 1e-12);
        // Epoch 2: 0.4 and 0.8 → 0.6 ± 0.2828….
        assert!((leg[1].1.0 - 0.6).abs() < 1e-12);
        assert!((leg[1].1.1 - 0.08f64.sqrt()).abs() < 1e-12);
        // Arm only in one run at one epoch: that value, std 0.
        assert_eq!(series[1], ("arm".to_string(), vec![(2.0, (0.5, 0.0))]));
    }

    #[test]
    fn fig3b_report_names_a_run_without_per_class_columns() {
        let dir = std::env::temp_dir().join(format!("fit-fig3b-{}", std::process::id()));
        let (with, without) = (dir.join("with"), dir.join("without"));
        for d in [&with, &without] {
            std::fs::create_dir_all(d).unwrap();
        }
        let rows = vec![
            class_row(1, &[("leg", 0.25)]),
            class_row(2, &[("leg", 0.5)]),
        ];
        crate::train::run_log::write_rows(&with.join("metrics.csv"), &rows).unwrap();
        let bare = vec![class_row(1, &[])];
        crate::train::run_log::write_rows(&without.join("metrics.csv"), &bare).unwrap();
        let png = dir.join("f.png");
        let text = fig3b_report(std::slice::from_ref(&with), &png).unwrap();
        assert!(text.contains("| leg | 50.0 ± 0.0 | 50.0 |"), "{text}");
        assert!(png.is_file());
        let err = fig3b_report(&[with.clone(), without.clone()], &png).unwrap_err();
        let msg = format!("{err:#}");
        assert!(
            msg.contains("without") && msg.contains("per-class"),
            "{msg}"
        );
        let missing = fig3b_report(&[dir.join("none")], &png).unwrap_err();
        assert!(format!("{missing:#}").contains("not found"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn fig3b_draws_one_line_per_class_higher_for_the_better_class() {
        let rows: Vec<EpochRow> = (1..=4)
            .map(|epoch| EpochRow {
                epoch,
                loss: Default::default(),
                val: Default::default(),
                seconds: 1.0,
                pa_by_class: vec![("leg".into(), 0.9), ("back".into(), 0.1 * epoch as f64)],
            })
            .collect();
        let img = render_fig3b(&[rows]).unwrap();
        let rows_of = |c: RGBColor| {
            let mut ys: Vec<u32> = (0..W)
                .flat_map(|x| (0..H).map(move |y| (x, y)))
                .filter(|&(x, y)| img.get_pixel(x, y).0 == [c.0, c.1, c.2])
                .map(|(_, y)| y)
                .collect();
            ys.sort_unstable();
            ys
        };
        let (leg, back) = (rows_of(COLOURS[1]), rows_of(COLOURS[2]));
        assert!(leg.len() > 100 && back.len() > 100);
        // Leg at PA 0.9 throughout lies above back (0.1 … 0.4).
        assert!(leg[leg.len() / 2] < back[back.len() / 2]);
    }
}
