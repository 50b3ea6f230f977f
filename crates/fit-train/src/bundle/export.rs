//! `fit-train export`: a trained run's best checkpoint written as a model folder, with its card.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use burn::prelude::Device;

use super::{CARD, Card, CountCheck, FORMAT_VERSION, FigureSet, WEIGHTS, save_weights};
use crate::eval::calibration::{CalibrationRun, calibrate, count_accuracy};
use fit_data::prepared::Dataset;
use fit_data::toolkit::ToolkitKind;

/// Samples of the `--k auto` calibration and of its check (k = 1, 2, 3 a third each).
const COUNT_SAMPLES: usize = 1500;
use crate::config::Config;
use crate::error::{Error, Result, ResultExt};
use crate::eval::tables::{Row, markdown};
use crate::train::checkpoint;
use fit_data::partnet::Split;
use fit_data::prepared::Manifest;

/// What to export and what to write on the card.
#[derive(Debug, Clone)]
pub struct ExportPlan {
    /// The training run (its best epoch is exported).
    pub run: PathBuf,
    /// The model folder to write.
    pub out: PathBuf,
    /// The card's name (`chair`); the folder's name when empty.
    pub name: String,
    /// The recipe's config file, as the card names it.
    pub recipe: String,
    /// The training data's generator (`v2`).
    pub generator: String,
    /// The code commit.
    pub commit: String,
    /// The machine the figures were measured on.
    pub machine: String,
    /// The weights' licence.
    pub licence: String,
    /// `(set, command, fit-eval table JSON)` per evaluation of this run.
    pub figures: Vec<(String, String, PathBuf)>,
    /// Replace an existing model folder (else it is refused).
    pub replace: bool,
}

/// `YYYY-MM-DD` of a day count since 1970-01-01 (proleptic Gregorian; Hinnant's algorithm).
pub(crate) fn civil_date(days: i64) -> String {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}")
}

/// Today's UTC date.
fn today() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    civil_date(secs.div_euclid(86_400))
}

fn read_rows(path: &Path) -> Result<Vec<Row>> {
    let text = std::fs::read_to_string(path).with_context(|| path.display().to_string())?;
    serde_json::from_str(&text)
        .map_err(|e| Error::input(path, format!("not a fit-eval table (table1-*.json): {e}")))
}

/// The card as Markdown (the folder's README.md).
pub(crate) fn card_markdown(card: &Card) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# fit-rs model `{}`\n", card.name);
    let _ = writeln!(
        s,
        "FiT (assembly completion: which loose parts finish an incomplete assembly, and each \
         one's 6-DoF pose) trained on procedural {} items of the project's generator `{}`. \
         Written by `fit-train export` from `card.json`; do not edit by hand.\n",
        card.category, card.generator
    );
    let _ = writeln!(s, "| | |\n|---|---|");
    let rows = [
        ("format version", card.format_version.to_string()),
        ("recipe", format!("`{}`", card.recipe)),
        ("generator", card.generator.clone()),
        ("seed / epoch", format!("{} / {}", card.seed, card.epoch)),
        (
            "frame",
            format!(
                "{:?} (the given parts' box, as fit-complete normalises)",
                card.frame
            )
            .to_lowercase(),
        ),
        ("points per part", card.prepare.points_per_part.to_string()),
        (
            "`--k auto` threshold",
            card.calibration
                .as_ref()
                .map_or("not calibrated".into(), |c| {
                    format!(
                        "{:.3}, calibrated on {} validation samples ({} toolkit, k = {:?}{})",
                        c.threshold,
                        c.samples,
                        c.toolkit,
                        c.ks,
                        match c.selection {
                            crate::eval::Selection::Slots => ", scores with the slot bonus",
                            crate::eval::Selection::Model => "",
                        }
                    )
                }),
        ),
        (
            "`--k auto` right count",
            card.k_auto_test
                .as_ref()
                .map_or("not measured".into(), |t| {
                    format!(
                        "{:.1} % of {} {} samples ({} toolkit, k = 1, 2, 3)",
                        100.0 * t.share,
                        t.samples,
                        t.split,
                        t.toolkit
                    )
                }),
        ),
        ("code commit", format!("`{}`", card.commit)),
        ("date", card.date.clone()),
        ("machine", card.machine.clone()),
        ("licence", card.licence.clone()),
    ];
    for (k, v) in rows {
        let _ = writeln!(s, "| {k} | {v} |");
    }
    let _ = writeln!(
        s,
        "\n## Use\n\n```sh\nfit-complete --model {} --assembly ASSEMBLY --toolkit PARTS --out DIR\n```\n\n\
         fit-complete ranks first a part that matches a given one and has a free place in the \
         assembly (a fourth leg, a second side panel; `--select slots`) and puts such a part at \
         the free mirror image or half turn of the given one nearest the model's pose \
         (`--place slots`); both are its defaults (`--select model --place model` use the \
         model alone). The figure sets named \"slot selection and placement\" are that \
         setting, the others the model alone.\n",
        card.name
    );
    let _ = writeln!(s, "## Figures\n");
    if card.figures.is_empty() {
        let _ = writeln!(s, "None measured.\n");
    }
    for f in &card.figures {
        let _ = writeln!(
            s,
            "### {}\n\n`{}`\n\n{}",
            f.set,
            f.command,
            markdown(&f.rows, false)
        );
    }
    let _ = writeln!(
        s,
        "MA, PA and CA in percent; ± the 95 % half-widths over samples. Real furniture is far \
         harder than the procedural test split: read both rows before trusting a completion."
    );
    s
}

/// Writes the model folder `plan.out` from `plan.run` (see [`ExportPlan`]): to a temporary
/// sibling first, loaded back to check it, then renamed into place.
pub fn export(plan: &ExportPlan, device: &Device) -> Result<Card> {
    if plan.out.exists() && !plan.replace {
        return Err(Error::input(
            &plan.out,
            "already exists (--replace to write the new model over it)",
        ));
    }
    let resolved = checkpoint::resolve(&plan.run)?;
    let config_path = plan.run.join("config.toml");
    let cfg = Config::load(&config_path)?;
    let manifest = Manifest::read(&cfg.data.prep, Split::Train).with_context(|| {
        format!(
            "{}: the run's prepared data (data.prep) says how parts are sampled",
            config_path.display()
        )
    })?;
    let model = checkpoint::load(&resolved, device)?;
    // `--k auto`: calibrated on the validation split, checked on the test split.
    let count_run = CalibrationRun {
        k_max: 3,
        seed: cfg.eval.seed,
        limit: COUNT_SAMPLES,
        batch_size: cfg.eval.batch_size,
        epoch: resolved.epoch,
        toolkit: ToolkitKind::Box,
        // fit-complete ranks and counts with the slot bonus by default.
        selection: crate::eval::Selection::Slots,
    };
    let split = |sp: Split| {
        Dataset::load(&cfg.data.prep, sp).with_context(|| {
            format!(
                "{}: the run's prepared data (data.prep)",
                config_path.display()
            )
        })
    };
    let calibration = calibrate(&model, device, &split(Split::Val)?.shapes, count_run);
    let (share, samples) = count_accuracy(
        &model,
        device,
        &split(Split::Test)?.shapes,
        calibration.threshold,
        count_run,
    );
    let k_auto_test = Some(CountCheck {
        share,
        samples,
        split: "test".into(),
        toolkit: ToolkitKind::Box.name().into(),
    });
    let figures = plan
        .figures
        .iter()
        .map(|(set, command, path)| {
            Ok(FigureSet {
                set: set.clone(),
                command: command.clone(),
                rows: read_rows(path)?,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let name = if plan.name.is_empty() {
        plan.out
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    } else {
        plan.name.clone()
    };
    let card = Card {
        format_version: FORMAT_VERSION,
        name,
        category: manifest.category.clone(),
        recipe: plan.recipe.clone(),
        commit: plan.commit.clone(),
        date: today(),
        machine: plan.machine.clone(),
        generator: plan.generator.clone(),
        seed: cfg.train.seed,
        epoch: resolved.epoch,
        frame: cfg.train.frame,
        prepare: manifest.settings.clone(),
        model: cfg.model.clone(),
        calibration: Some(calibration),
        k_auto_test,
        figures,
        licence: plan.licence.clone(),
    };

    let parent = plan
        .out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).with_context(|| parent.display().to_string())?;
    let leaf = plan
        .out
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "model".into());
    let tmp = parent.join(format!(".{leaf}.tmp-{}", std::process::id()));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).with_context(|| tmp.display().to_string())?;
    }
    std::fs::create_dir_all(&tmp).with_context(|| tmp.display().to_string())?;
    save_weights(&model, &tmp.join(WEIGHTS))?;
    fit_data::io::write_json(&tmp.join(CARD), &card)?;
    std::fs::copy(&config_path, tmp.join("config.toml"))
        .with_context(|| config_path.display().to_string())?;
    fit_data::io::write_atomic(&tmp.join("README.md"), |w| {
        w.write_all(card_markdown(&card).as_bytes())
    })?;
    // Readable by everyone, as an installed file is (the writers make private files).
    #[cfg(unix)]
    for f in [WEIGHTS, CARD, "config.toml", "README.md"] {
        use std::os::unix::fs::PermissionsExt;
        let path = tmp.join(f);
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o644))
            .with_context(|| path.display().to_string())?;
    }
    // What was written loads: the card parses and every tensor fits.
    super::load(&tmp, device)?;

    if plan.out.exists() {
        let old = parent.join(format!(".{leaf}.old-{}", std::process::id()));
        std::fs::rename(&plan.out, &old).with_context(|| plan.out.display().to_string())?;
        std::fs::rename(&tmp, &plan.out).with_context(|| plan.out.display().to_string())?;
        std::fs::remove_dir_all(&old).with_context(|| old.display().to_string())?;
    } else {
        std::fs::rename(&tmp, &plan.out).with_context(|| plan.out.display().to_string())?;
    }
    Ok(card)
}

#[cfg(test)]
mod tests {
    use super::civil_date;

    #[test]
    fn civil_dates_by_hand() {
        assert_eq!(civil_date(0), "1970-01-01");
        assert_eq!(civil_date(59), "1970-03-01");
        // 2000-02-29 (a leap day of a century leap year): 10 957 + 59 days.
        assert_eq!(civil_date(11_016), "2000-02-29");
        assert_eq!(civil_date(20_808), "2026-12-21");
        assert_eq!(civil_date(-1), "1969-12-31");
    }
}
