//! Plots as PNGs: the training curves (the loss terms on a log scale, validation MA / PA per
//! epoch) and the paper's Fig. 3(a) (MA and PA against the training negatives m2, with and
//! without the decoder's self-attention, over seeds). Drawn directly into an RGB image with
//! `fit_render::draw` (lines, bitmap text), so it needs no window, GPU or system font.

use std::path::Path;

use crate::error::{Error, Result};
use fit_render::draw::{line, text};
use image::{Rgb, RgbImage};

use crate::eval::tables::SeedRow;
use crate::train::run_log::EpochRow;

const W: u32 = 1100;
const H: u32 = 440;
const WHITE: Rgb<u8> = Rgb([255, 255, 255]);
const GREY: Rgb<u8> = Rgb([200, 200, 200]);
const BLACK: Rgb<u8> = Rgb([0, 0, 0]);
const COLOURS: [Rgb<u8>; 8] = [
    Rgb([0, 0, 0]),
    Rgb([31, 119, 180]),
    Rgb([214, 39, 40]),
    Rgb([44, 160, 44]),
    Rgb([255, 127, 14]),
    Rgb([148, 103, 189]),
    Rgb([140, 86, 75]),
    Rgb([227, 119, 194]),
];

/// One panel: series of (x, value), drawn in `[x0, x0 + w] × [y0, y0 + h]`; `xs` is the
/// range of x (epochs, or m2) and `xlabel` its name.
struct Panel {
    x0: i64,
    y0: i64,
    w: i64,
    h: i64,
    lo: f64,
    hi: f64,
    xs: (f64, f64),
    xlabel: &'static str,
}

impl Panel {
    fn map(&self, e: f64, v: f64) -> (i64, i64) {
        let fx = if self.xs.1 > self.xs.0 {
            (e - self.xs.0) / (self.xs.1 - self.xs.0)
        } else {
            0.5
        };
        let fy = if self.hi > self.lo {
            (v - self.lo) / (self.hi - self.lo)
        } else {
            0.5
        };
        (
            self.x0 + (fx * self.w as f64).round() as i64,
            self.y0 + self.h - (fy.clamp(0.0, 1.0) * self.h as f64).round() as i64,
        )
    }

    fn frame(&self, img: &mut RgbImage, title: &str, label: impl Fn(f64) -> String) {
        for k in 0..=4 {
            let v = self.lo + (self.hi - self.lo) * k as f64 / 4.0;
            let (_, y) = self.map(self.xs.0, v);
            line(img, (self.x0, y), (self.x0 + self.w, y), GREY);
            text(
                img,
                self.x0 - 8 * 7,
                y - 4,
                &format!("{:>6}", label(v)),
                BLACK,
            );
        }
        for k in 0..=4 {
            let e = self.xs.0 + (self.xs.1 - self.xs.0) * k as f64 / 4.0;
            let (x, _) = self.map(e, self.lo);
            line(img, (x, self.y0 + self.h), (x, self.y0 + self.h + 4), BLACK);
            text(
                img,
                x - 12,
                self.y0 + self.h + 10,
                &format!("{:.0}", e),
                BLACK,
            );
        }
        line(img, (self.x0, self.y0), (self.x0, self.y0 + self.h), BLACK);
        line(
            img,
            (self.x0, self.y0 + self.h),
            (self.x0 + self.w, self.y0 + self.h),
            BLACK,
        );
        text(img, self.x0, self.y0 - 20, title, BLACK);
        text(
            img,
            self.x0 + self.w / 2 - 20,
            self.y0 + self.h + 24,
            self.xlabel,
            BLACK,
        );
    }

    fn series(&self, img: &mut RgbImage, points: &[(f64, f64)], c: Rgb<u8>) {
        let pts: Vec<(i64, i64)> = points
            .iter()
            .filter(|(_, v)| v.is_finite())
            .map(|&(e, v)| self.map(e, v))
            .collect();
        for w in pts.windows(2) {
            line(img, w[0], w[1], c);
        }
        if let [p] = pts.as_slice() {
            line(img, (p.0 - 2, p.1), (p.0 + 2, p.1), c);
        }
    }

    /// A vertical bar from `lo` to `hi` at `x`, moved `dx` pixels sideways (so that the bars
    /// of several series at one x stay apart), with caps.
    fn error_bar(&self, img: &mut RgbImage, x: f64, (lo, hi): (f64, f64), c: Rgb<u8>, dx: i64) {
        let (px, top) = self.map(x, hi);
        let (_, bottom) = self.map(x, lo);
        let px = px + dx;
        line(img, (px, top), (px, bottom), c);
        line(img, (px - 3, top), (px + 3, top), c);
        line(img, (px - 3, bottom), (px + 3, bottom), c);
    }
}

/// Renders the curves of `rows`.
pub fn render(rows: &[EpochRow]) -> RgbImage {
    let mut img = RgbImage::from_pixel(W, H, WHITE);
    let first = rows.first().map_or(0.0, |r| r.epoch as f64);
    let last = rows.last().map_or(1.0, |r| r.epoch as f64);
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
    let logs: Vec<f64> = rows
        .iter()
        .flat_map(|r| terms.iter().map(move |(_, f)| f(r)))
        .filter(|v| *v > 0.0 && v.is_finite())
        .map(f64::log10)
        .collect();
    let (lo, hi) = logs
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(*v), b.max(*v)));
    let (lo, hi) = if logs.is_empty() {
        (-3.0, 1.0)
    } else {
        (lo.floor(), hi.ceil().max(lo.floor() + 1.0))
    };
    let left = Panel {
        x0: 80,
        y0: 50,
        w: 420,
        h: 320,
        lo,
        hi,
        xs: (first, last),
        xlabel: "epoch",
    };
    left.frame(&mut img, "training loss (log10)", |v| format!("{v:.1}"));
    for (i, (name, f)) in terms.iter().enumerate() {
        let pts: Vec<(f64, f64)> = rows
            .iter()
            .map(|r| (r.epoch as f64, f(r)))
            .filter(|(_, v)| *v > 0.0)
            .map(|(e, v)| (e, v.log10()))
            .collect();
        left.series(&mut img, &pts, COLOURS[i]);
        line(
            &mut img,
            (520, 60 + 16 * i as i64),
            (540, 60 + 16 * i as i64),
            COLOURS[i],
        );
        text(&mut img, 546, 56 + 16 * i as i64, name, COLOURS[i]);
    }
    let right = Panel {
        x0: 660,
        y0: 50,
        w: 420,
        h: 320,
        lo: 0.0,
        hi: 1.0,
        xs: (first, last),
        xlabel: "epoch",
    };
    right.frame(&mut img, "validation (k = 1, original)", |v| {
        format!("{v:.2}")
    });
    let ma: Vec<(f64, f64)> = rows.iter().map(|r| (r.epoch as f64, r.val.ma)).collect();
    let pa: Vec<(f64, f64)> = rows.iter().map(|r| (r.epoch as f64, r.val.pa)).collect();
    right.series(&mut img, &ma, COLOURS[1]);
    right.series(&mut img, &pa, COLOURS[2]);
    text(&mut img, 680, 60, "MA", COLOURS[1]);
    text(&mut img, 680, 76, "PA", COLOURS[2]);
    img
}

/// Writes the curves of `rows` to `path` as a PNG, atomically.
pub fn write_png(rows: &[EpochRow], path: &Path) -> Result<()> {
    write_image(&render(rows), path)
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
pub fn render_fig3a(rows: &[SeedRow]) -> RgbImage {
    let mut img = RgbImage::from_pixel(W, H, WHITE);
    let series = [fig3a_series(rows, 0), fig3a_series(rows, 3)];
    let m2s: Vec<f64> = series
        .iter()
        .flatten()
        .flat_map(|(_, _, p)| p.iter().map(|q| q.0))
        .collect();
    let xs = (
        m2s.iter().copied().fold(f64::INFINITY, f64::min).min(0.0),
        m2s.iter().copied().fold(0.0, f64::max).max(1.0),
    );
    for (i, (title, lines)) in ["MA, k = 1", "PA, k = 1"].iter().zip(&series).enumerate() {
        let panel = Panel {
            x0: 80 + 540 * i as i64,
            y0: 50,
            w: 420,
            h: 320,
            lo: 0.0,
            hi: 1.0,
            xs,
            xlabel: "m2 (training negatives)",
        };
        panel.frame(&mut img, title, |v| format!("{v:.2}"));
        for (j, (toolkit, with, pts)) in lines.iter().enumerate() {
            let c = COLOURS[1 + j % (COLOURS.len() - 1)];
            let means: Vec<(f64, f64)> = pts.iter().map(|&(x, (m, _))| (x, m)).collect();
            panel.series(&mut img, &means, c);
            for &(x, (m, d)) in pts.iter().filter(|(_, (m, _))| m.is_finite()) {
                panel.error_bar(&mut img, x, (m - d, m + d), c, 5 * j as i64 - 7);
            }
            let label = format!("{} {toolkit}", if *with { "w" } else { "wo" });
            let y = 60 + 16 * j as i64;
            let x = panel.x0 + panel.w - 130;
            line(&mut img, (x, y), (x + 20, y), c);
            text(&mut img, x + 26, y - 4, &label, c);
        }
    }
    img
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
    write_image(&render_fig3a(rows), path)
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
        let img = render_fig3a(&rows);
        // The MA panel maps m2 = 0 to its left edge, m2 = 20 to its right edge.
        let (x0, y0, w, h) = (80i64, 50i64, 420i64, 320i64);
        let at = |x: i64, v: f64| {
            let y = y0 + h - (v * h as f64).round() as i64;
            *img.get_pixel(x as u32, y as u32)
        };
        assert_eq!(at(x0 + w, 0.8), COLOURS[1], "w, m2 = 20, MA 0.8");
        assert_eq!(at(x0 + w, 0.6), COLOURS[2], "wo, m2 = 20, MA 0.6");
        assert_eq!(at(x0 + w, 0.3), WHITE, "nothing drawn where no series is");
    }
}
