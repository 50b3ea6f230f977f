//! Training curves as a PNG: the loss terms (log scale) and the validation MA / PA per epoch.
//! Drawn directly into an RGB image with `fit_render::draw` (lines, bitmap text), so it needs
//! no window, GPU or system font.

use std::path::Path;

use crate::error::{Error, Result};
use fit_render::draw::{line, text};
use image::{Rgb, RgbImage};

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

/// One panel: series of (epoch, value), drawn in `[x0, x0 + w] × [y0, y0 + h]`.
struct Panel {
    x0: i64,
    y0: i64,
    w: i64,
    h: i64,
    lo: f64,
    hi: f64,
    epochs: (f64, f64),
}

impl Panel {
    fn map(&self, e: f64, v: f64) -> (i64, i64) {
        let fx = if self.epochs.1 > self.epochs.0 {
            (e - self.epochs.0) / (self.epochs.1 - self.epochs.0)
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
            let (_, y) = self.map(self.epochs.0, v);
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
            let e = self.epochs.0 + (self.epochs.1 - self.epochs.0) * k as f64 / 4.0;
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
            "epoch",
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
        epochs: (first, last),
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
        epochs: (first, last),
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
    let bytes = fit_render::png_bytes(&render(rows))
        .map_err(|e| Error::Input(format!("{}: {e}", path.display())))?;
    fit_data::io::write_atomic(path, |w| w.write_all(&bytes))?;
    Ok(())
}
