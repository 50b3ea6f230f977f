//! What one `fit-eval` evaluation does, validated before anything runs (stage one of the
//! binary: raw options → [`EvalPlan`]): the config (`--config`, or the checkpoint's run's own),
//! the split, the k values and toolkits, the predictor, the frame, where the tables go and
//! under which name.

use std::path::PathBuf;

use fit_data::frame::Frame;
use fit_data::partnet::Split;
use fit_data::toolkit::ToolkitKind;

use super::{Placement, Selection};
use crate::config::Config;
use crate::error::{Error, Result};
use crate::train::checkpoint::{self, Resolved};

/// The options of an evaluation, as given (`fit-eval`'s flags).
#[derive(Debug, Clone, Default)]
pub struct EvalOptions {
    /// `--config`.
    pub config: Option<PathBuf>,
    /// `--checkpoint`: a run folder or a checkpoint file.
    pub checkpoint: Option<PathBuf>,
    /// `--baseline`: `random` or `oracle`.
    pub baseline: Option<String>,
    /// `--random-seed`.
    pub random_seed: Option<u64>,
    /// `--k`.
    pub ks: Option<Vec<usize>>,
    /// `--toolkit`.
    pub toolkits: Option<Vec<String>>,
    /// `--prep`.
    pub prep: Option<PathBuf>,
    /// `--split`.
    pub split: String,
    /// `--table`: 1 or 3.
    pub table: u32,
    /// `--out`.
    pub out: Option<PathBuf>,
    /// `--known-parts`.
    pub known_parts: bool,
    /// `--frame`.
    pub frame: Option<Frame>,
    /// `--place`.
    pub place: Placement,
    /// `--select`.
    pub select: Selection,
}

/// Where the predictions come from.
#[derive(Debug, Clone)]
pub enum Source {
    /// `--baseline random`, its scores drawn with this seed.
    Random(Option<u64>),
    /// `--baseline oracle`.
    Oracle,
    /// `--checkpoint`: a resolved run and epoch.
    Checkpoint(Resolved),
}

/// A validated evaluation.
#[derive(Debug, Clone)]
pub struct EvalPlan {
    /// The configuration (data and evaluation settings).
    pub cfg: Config,
    /// The split evaluated.
    pub split: Split,
    /// The k values.
    pub ks: Vec<usize>,
    /// The toolkits.
    pub kinds: Vec<ToolkitKind>,
    /// The predictor.
    pub source: Source,
    /// The missing parts are known (the oracle selects).
    pub known_parts: bool,
    /// The frame the model sees the samples in.
    pub frame: Frame,
    /// Folder of the tables (and the pictures by default).
    pub out: PathBuf,
    /// `tableN-SPLIT[-FRAME][-slots][-select]`.
    pub stem: String,
    /// The title line of the printed table.
    pub title: String,
    /// What the user should know before the numbers (another run's data, …).
    pub notes: Vec<String>,
}

impl EvalPlan {
    /// Raw options → a validated plan.
    pub fn new(o: &EvalOptions) -> Result<EvalPlan> {
        let resolved = match &o.checkpoint {
            Some(ck) if o.baseline.is_none() => Some(checkpoint::resolve(ck)?),
            _ => None,
        };
        let (mut cfg, notes) = load_config(o, resolved.as_ref())?;
        if let Some(prep) = &o.prep {
            cfg.data.prep = prep.clone();
        }
        let split: Split = o.split.parse()?;
        let ks = o.ks.clone().unwrap_or_else(|| cfg.eval.ks.clone());
        if let Some(&bad) = ks.iter().find(|&&k| k == 0) {
            return Err(Error::usage(
                format!("--k {bad}"),
                "k is the number of missing parts and must be at least 1",
            ));
        }
        let kinds: Vec<ToolkitKind> = match &o.toolkits {
            Some(list) => list
                .iter()
                .map(|t| t.parse())
                .collect::<std::result::Result<_, _>>()?,
            None => cfg.eval.toolkit_kinds()?,
        };
        if o.table != 1 && o.table != 3 {
            return Err(Error::usage(
                format!("--table {}", o.table),
                "not a table fit-eval makes (1 or 3)",
            ));
        }
        let ks = if o.table == 3 { vec![2] } else { ks };
        let mut known_parts = o.known_parts || cfg.eval.known_parts;
        let source = match (o.baseline.as_deref(), resolved) {
            (Some("random"), _) => Source::Random(o.random_seed),
            (Some("oracle"), _) => Source::Oracle,
            (Some(b), _) => {
                return Err(Error::usage(
                    format!("--baseline {b}"),
                    "unknown baseline (expected random or oracle)",
                ));
            }
            (None, Some(resolved)) => {
                known_parts |= resolved.known_parts;
                Source::Checkpoint(resolved)
            }
            (None, None) => {
                return Err(Error::usage(
                    "--checkpoint",
                    "give --checkpoint RUN (or --baseline random|oracle)",
                ));
            }
        };
        if o.random_seed.is_some() && !matches!(source, Source::Random(_)) {
            return Err(Error::usage(
                "--random-seed",
                "seeds the scores of --baseline random, and no other predictor",
            ));
        }
        let out = o.out.clone().unwrap_or_else(|| match &source {
            Source::Checkpoint(r) => r.run.join("eval"),
            _ => PathBuf::from("runs/eval").join(o.baseline.clone().unwrap_or_default()),
        });
        // A baseline has no run, so no frame of its own: the prepared one.
        let own_frame = match &source {
            Source::Checkpoint(r) => r.frame,
            _ => Frame::Shape,
        };
        let frame = o.frame.unwrap_or(own_frame);
        let suffix = match frame {
            f if f == own_frame => "",
            Frame::Given => "-given",
            Frame::Shape => "-shape",
        };
        let place = match o.place {
            Placement::Model => "",
            Placement::Slots => "-slots",
        };
        let select = match o.select {
            Selection::Model => "",
            Selection::Slots => "-select",
        };
        let stem = format!("table{}-{}{suffix}{place}{select}", o.table, split.name());
        let mut title = match &o.baseline {
            Some(b) => format!("Table {} — baseline {b}, {} split", o.table, split.name()),
            None => format!(
                "Table {} — {}, {} split",
                o.table,
                o.checkpoint
                    .as_ref()
                    .map(|p| p.display().to_string())
                    .unwrap_or_default(),
                split.name()
            ),
        };
        if o.place == Placement::Slots {
            title.push_str(", slot placement");
        }
        if o.select == Selection::Slots {
            title.push_str(", slot selection");
        }
        Ok(EvalPlan {
            cfg,
            split,
            ks,
            kinds,
            source,
            known_parts,
            frame,
            out,
            stem,
            title,
            notes,
        })
    }
}

/// The evaluation's configuration: `--config`, or the checkpoint's run's own. When both are
/// there and their data differ, a note names both locations: the numbers are of `--config`'s.
fn load_config(o: &EvalOptions, resolved: Option<&Resolved>) -> Result<(Config, Vec<String>)> {
    let run_config = resolved.map(|r| r.run.join("config.toml"));
    let Some(path) = o.config.as_ref().or(run_config.as_ref()) else {
        return Err(Error::usage(
            "--config",
            "give --config (or --checkpoint RUN, whose RUN/config.toml is then used)",
        ));
    };
    let cfg = Config::load(path)?;
    let mut notes = Vec::new();
    if let (Some(_), Some(run_path)) = (&o.config, &run_config)
        && let Ok(trained) = Config::load(run_path)
        && trained.data.prep != cfg.data.prep
    {
        notes.push(format!(
            "evaluating on {} (data.prep of {}); the run was trained on {} ({})",
            cfg.data.prep.display(),
            path.display(),
            trained.data.prep.display(),
            run_path.display()
        ));
    }
    Ok((cfg, notes))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../configs/tiny.toml")
    }

    fn options() -> EvalOptions {
        EvalOptions {
            config: Some(tiny()),
            baseline: Some("random".into()),
            split: "test".into(),
            table: 1,
            ..EvalOptions::default()
        }
    }

    #[test]
    fn a_reference_plan_names_its_tables_by_the_settings() {
        let plan = EvalPlan::new(&EvalOptions {
            ks: Some(vec![1, 2]),
            toolkits: Some(vec!["box".into()]),
            place: Placement::Slots,
            select: Selection::Slots,
            ..options()
        })
        .unwrap();
        assert_eq!(plan.ks, [1, 2]);
        assert_eq!(plan.kinds, [ToolkitKind::Box]);
        assert_eq!(plan.stem, "table1-test-slots-select");
        assert_eq!(plan.out, PathBuf::from("runs/eval/random"));
        assert!(
            plan.title.ends_with("slot placement, slot selection"),
            "{}",
            plan.title
        );
        // Table 3 is k = 2 whatever --k says.
        let t3 = EvalPlan::new(&EvalOptions {
            table: 3,
            ..options()
        })
        .unwrap();
        assert_eq!((t3.ks, t3.stem.as_str()), (vec![2], "table3-test"));
    }

    #[test]
    fn bad_options_are_refused_naming_the_option() {
        for (o, needle) in [
            (
                EvalOptions {
                    ks: Some(vec![0]),
                    ..options()
                },
                "--k 0",
            ),
            (
                EvalOptions {
                    table: 2,
                    ..options()
                },
                "--table 2",
            ),
            (
                EvalOptions {
                    baseline: Some("best".into()),
                    ..options()
                },
                "--baseline best",
            ),
            (
                EvalOptions {
                    baseline: None,
                    ..options()
                },
                "--checkpoint",
            ),
            (
                EvalOptions {
                    baseline: Some("oracle".into()),
                    random_seed: Some(1),
                    ..options()
                },
                "--random-seed",
            ),
            (
                EvalOptions {
                    config: None,
                    ..options()
                },
                "--config",
            ),
            (
                EvalOptions {
                    toolkits: Some(vec!["crate".into()]),
                    ..options()
                },
                "crate",
            ),
        ] {
            let err = EvalPlan::new(&o).unwrap_err().to_string();
            assert!(err.contains(needle), "{needle}: {err}");
        }
    }
}
