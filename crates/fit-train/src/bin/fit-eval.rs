//! `fit-eval --config configs/chair.toml --checkpoint runs/chair` (a run folder: its best
//! epoch; or a `RUN/checkpoint/model-E.bpk` file)
//! prints the paper's Table 1 (or Table 3) and writes it as JSON and CSV.
//!
//! Without `--config`, a checkpoint is evaluated on the data and with the evaluation settings
//! of its own run (`RUN/config.toml`). An earlier table with other settings (other k or
//! toolkits) is never replaced silently: fit-eval refuses and names both, unless `--force`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::Parser;

use fit_data::frame::Frame;
use fit_data::partnet::Split;
use fit_data::prepared::Dataset;
use fit_data::toolkit::ToolkitKind;
use fit_train::eval::plan::{EvalOptions, EvalPlan, Source};
use fit_train::eval::tables;
use fit_train::eval::{EvalRun, Placement, Predictor, SampleRecord, Selection, evaluate};

/// Evaluate FiT (or a reference) on every missing-part combination and toolkit.
#[derive(Parser)]
#[command(
    name = "fit-eval",
    version,
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Sub>,
    /// TOML configuration (data location, evaluation defaults) [default with --checkpoint:
    /// the run's own RUN/config.toml].
    #[arg(long, required_unless_present_any = ["compare", "checkpoint"])]
    config: Option<PathBuf>,
    /// Instead of evaluating: put finished evaluations side by side, one table. Each is a run
    /// folder (its eval/tableN-SPLIT.json, as --table and --split say) or such a JSON file.
    #[arg(long, num_args = 1.., value_name = "RUN")]
    compare: Vec<PathBuf>,
    /// With --compare: runs named NAME-seedS are one variant NAME, reported as mean ± sample
    /// standard deviation over its seeds.
    #[arg(long, requires = "compare")]
    over_seeds: bool,
    /// With --compare: also draw the paper's Fig. 3(a) (MA and PA at k = 1 against m2, with
    /// and without the decoder's self-attention, mean ± std over seeds) from the variants
    /// `scripts/table.sh 3a` names (`self-attn-m2-N`, `no-self-attn-m2-N`) as a PNG.
    #[arg(long, requires = "compare", value_name = "FILE.png")]
    fig3a: Option<PathBuf>,
    /// A run folder (its best epoch by validation MA) or a RUN/checkpoint/model-E.bpk file; not
    /// needed with --baseline.
    #[arg(long)]
    checkpoint: Option<PathBuf>,
    /// Reference instead of a model: `random` (random selection, identity poses) or `oracle`
    /// (the right parts at their ground-truth poses: the bound of the metrics).
    #[arg(long)]
    baseline: Option<String>,
    /// Seed of `--baseline random`'s scores [default: the config's eval.seed]. Only the scores:
    /// the samples (combinations, toolkits) stay those of eval.seed, as for every other row, so
    /// `scripts/table.sh --seeds N` draws the reference once per seed on the same samples.
    #[arg(long, value_name = "SEED")]
    random_seed: Option<u64>,
    /// Numbers of missing parts, comma separated [default: config's eval.ks].
    #[arg(long, value_delimiter = ',')]
    k: Option<Vec<usize>>,
    /// Toolkits, comma separated [default: config's eval.toolkits].
    #[arg(long, value_delimiter = ',')]
    toolkit: Option<Vec<String>>,
    /// Evaluate on this prepared folder instead of the config's `data.prep` (for example real
    /// furniture prepared by `fit-data prepare` or `import`: `scripts/real-dev.sh` does both).
    #[arg(long, value_name = "DIR")]
    prep: Option<PathBuf>,
    /// Split to evaluate.
    #[arg(long, default_value = "test")]
    split: String,
    /// Which table: 1 (k × toolkit) or 3 (k = 2, identical vs non-identical pairs).
    #[arg(long, default_value_t = 1)]
    table: u32,
    /// Write one JSON line per evaluated sample.
    #[arg(long)]
    dump_predictions: Option<PathBuf>,
    /// Folder for tableN.json / tableN.csv [default: next to the checkpoint, or runs/eval].
    #[arg(long)]
    out: Option<PathBuf>,
    /// The missing parts are known (Table 6's "pose pred"): the oracle selects, the model only
    /// places, MA is n/a. Also on when the config or the checkpoint's run sets eval.known_parts.
    #[arg(long)]
    known_parts: bool,
    /// The frame the model sees each sample in: `shape` (the prepared frame, the complete
    /// shape's box; the paper's) or `given` (re-normalised by the given parts' box, as
    /// fit-complete must normalise a user's assembly) [default: the frame the run trained in,
    /// `train.frame`]. Scores are taken in the prepared frame either way; in a frame other
    /// than the run's the tables are written as tableN-SPLIT-FRAME.{json,csv}.
    #[arg(long, value_parser = parse_frame)]
    frame: Option<Frame>,
    /// Where the selected parts go: `model` (the predicted poses; the paper's) or `slots` (a
    /// selected part identical to a given part goes to the free mirror image or half turn of
    /// that part nearest its predicted pose; docs/metrics.md). With `slots` the tables are
    /// written as tableN-SPLIT[-FRAME]-slots.{json,csv}.
    #[arg(long, default_value = "model")]
    place: Placement,
    /// How the candidates are ranked: `model` (the scores; the paper's) or `slots` (a
    /// candidate that matches a given part with a free mirror image or half turn gets 0.5 on
    /// its score; docs/metrics.md). With `slots` the tables are written as
    /// tableN-SPLIT[-FRAME][-slots]-select.{json,csv}.
    #[arg(long, default_value = "model")]
    select: Selection,
    /// Evaluate at most this many samples per setting (spread evenly); 0 = all.
    #[arg(long, default_value_t = 0)]
    max_samples: usize,
    /// Draw this many evaluated samples (spread over the run) as PNGs: prediction (given grey,
    /// correct green, wrong red) beside the ground truth.
    #[arg(long, default_value_t = 0)]
    render: usize,
    /// Draw the paper's Fig. 2, panels (a) and (b), into this PNG from the evaluated k = 1
    /// samples: per toolkit, the completion of median "SCD added" among the samples picked and
    /// placed right, beside the wrong pick of lowest "SCD added" (a plausible wrong one).
    #[arg(long, value_name = "PNG")]
    figure2: Option<PathBuf>,
    /// Draw the paper's Fig. 2 (c) into this PNG: one k = 1 sample completed by --checkpoint
    /// and by each --ablation, beside the ground truth. The sample: of those the checkpoint
    /// picks and places right while every ablation picks right and places wrong, the one of
    /// median "SCD added" summed over the ablations (first toolkit evaluated).
    #[arg(long, value_name = "PNG", requires_all = ["ablation", "checkpoint"])]
    figure2c: Option<PathBuf>,
    /// With --figure2c: NAME=RUN, a run trained without one component (for example
    /// no-concat=runs/fig2c/concat-none); evaluated on the same samples (repeatable).
    #[arg(long, value_name = "NAME=RUN", requires = "figure2c")]
    ablation: Vec<String>,
    /// Folder for the --render pictures [default: OUT/render].
    #[arg(long)]
    render_dir: Option<PathBuf>,
    /// Device (cpu, flex, ndarray, wgpu, …); default: BURN_DEVICE, else cpu.
    #[arg(long)]
    device: Option<String>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Replace an earlier table of other settings (other k or toolkits) in the output folder.
    #[arg(long)]
    force: bool,
}

#[derive(clap::Subcommand)]
enum Sub {
    /// One of the paper's comparison tables: trains every variant the table needs
    /// (configs/tables/TABLE.toml: `--set` overrides of the base config), evaluates each, and
    /// prints the table (Markdown) with a CSV beside it. Finished variants (in OUT, or kept in
    /// results/) are reused unless --force, interrupted ones resumed, and a variant whose
    /// training another table of OUT has finished (the same effective config, seed and
    /// devices) is copied from it or its checkpoint evaluated again. For an OUT under runs/,
    /// each variant's result files are kept in results/ as it finishes. Needs fit-train and
    /// fit-data beside this binary (`cargo build --release -p fit-data -p fit-train`).
    Table(TableArgs),
    /// The paper's Fig. 3(b) over seeds: validation PA per epoch by the missing part's class,
    /// the mean over the runs with a band of ± one standard deviation, from each RUN's
    /// metrics.csv; prints each class's PA at the last epoch (mean ± std, and each run's) as a
    /// Markdown table on stdout.
    Fig3b(Fig3bArgs),
}

#[derive(clap::Args)]
struct Fig3bArgs {
    /// fit-train run folders (one per seed).
    #[arg(required = true, value_name = "RUN")]
    runs: Vec<PathBuf>,
    /// The PNG written.
    #[arg(long, value_name = "FILE.png")]
    out: PathBuf,
}

#[derive(clap::Args)]
struct TableArgs {
    /// The table: 1 (FiT on the config's data), 2 (baselines and references), 3 (Table 1's
    /// runs at k = 2 by pair kind), 4 (pose concatenation), 5 (loss terms), 6 (tasks), 7
    /// (layers), 3a (decoder self-attention × m2, with Fig. 3(a)).
    table: String,
    /// Base config; its procedural data is made and prepared first if missing (the shipped
    /// synth-* and quickstart configs).
    #[arg(long, default_value = "configs/quickstart.toml")]
    config: PathBuf,
    /// train.epochs for every variant [default: the config's].
    #[arg(long)]
    epochs: Option<usize>,
    /// Train every variant with train.seed = 0 … N−1 (runs VARIANT-seedS) and report mean ±
    /// sample std over the seeds; the test samples (eval.seed) stay the same for every seed.
    #[arg(long)]
    seeds: Option<usize>,
    /// The k values evaluated [default: the table's].
    #[arg(long, value_delimiter = ',')]
    k: Option<Vec<usize>>,
    /// Where the runs and the table go.
    #[arg(long, default_value = "runs/tables")]
    out: PathBuf,
    /// Train and evaluate only these variants (names as printed, with or without -seedS);
    /// the others join the table if they finished earlier.
    #[arg(long, value_delimiter = ',')]
    only: Vec<String>,
    /// An extra override for every variant (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// fit-train's --devices for every variant (e.g. cpu:0,cpu:1).
    #[arg(long)]
    devices: Option<String>,
    /// Train and evaluate N variants at a time, each with RAYON_NUM_THREADS = cores / N unless
    /// it is set; the numbers do not depend on it.
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Train and evaluate again what has finished.
    #[arg(long)]
    force: bool,
}

/// `fit-eval table`: the raw arguments → a plan (what each variant needs) → its run.
fn table(a: &TableArgs) -> Result<()> {
    // As typed, an argument with characters a shell reads specially quoted, so that
    // meta.json's command runs again as is.
    let command = std::env::args()
        .enumerate()
        .map(|(i, a)| {
            if i == 0 {
                "fit-eval".to_string()
            } else {
                shell_word(&a)
            }
        })
        .collect::<Vec<_>>()
        .join(" ");
    let plan = fit_train::table::Plan::new(fit_train::table::Options {
        table: a.table.clone(),
        config: a.config.clone(),
        epochs: a.epochs,
        seeds: a.seeds,
        ks: a.k.clone(),
        out: a.out.clone(),
        only: a.only.clone(),
        sets: a.sets.clone(),
        devices: a.devices.clone(),
        jobs: a.jobs,
        force: a.force,
        command,
        root: PathBuf::from("."),
    })?;
    plan.run()?;
    Ok(())
}

/// `a` as a shell reads it back: as is when plain, else in single quotes.
fn shell_word(a: &str) -> String {
    let plain = !a.is_empty()
        && a.chars()
            .all(|c| c.is_ascii_alphanumeric() || "_./,=:+-".contains(c));
    if plain {
        a.to_string()
    } else {
        format!("'{}'", a.replace('\'', "'\\''"))
    }
}

fn parse_frame(s: &str) -> Result<Frame, String> {
    match s {
        "shape" => Ok(Frame::Shape),
        "given" => Ok(Frame::Given),
        other => Err(format!("no frame '{other}' (shape or given)")),
    }
}

/// `--compare`: the tables of finished evaluations side by side.
fn compare(cli: &Cli) -> Result<()> {
    let stem = format!("table{}-{}", cli.table, cli.split);
    let mut runs = Vec::new();
    for p in &cli.compare {
        let (file, name) = if p.is_dir() {
            (
                p.join("eval").join(format!("{stem}.json")),
                p.file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default(),
            )
        } else {
            // fit-eval names its files tableN-SPLIT.json, so the folder says which run it is.
            let label = p.parent().and_then(|d| d.file_name()).or(p.file_stem());
            (
                p.clone(),
                label
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default(),
            )
        };
        let rows: Vec<tables::Row> = fit_data::io::read_json(&file).with_context(|| {
            format!(
                "{}: run fit-eval on it first (with --table {} --split {})",
                p.display(),
                cli.table,
                cli.split
            )
        })?;
        runs.push((name, rows));
    }
    let out = cli
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs/compare"));
    // Fig. 3(a) and the table over seeds both read the runs grouped by variant.
    let by_variant = (cli.fig3a.is_some() || cli.over_seeds).then(|| tables::over_seeds(&runs));
    if let (Some(file), Some(rows)) = (&cli.fig3a, &by_variant) {
        fit_train::plot::write_fig3a_png(rows, file)?;
        eprintln!("wrote {}", file.display());
    }
    if let (true, Some(rows)) = (cli.over_seeds, &by_variant) {
        println!(
            "Table {} — {} split, mean ± std over seeds\n\n{}",
            cli.table,
            cli.split,
            tables::over_seeds_markdown(rows, cli.table == 3)
        );
        let file = out.join(format!("seeds-{stem}.csv"));
        fit_data::io::write_atomic(&file, |w| {
            w.write_all(tables::over_seeds_csv(rows).as_bytes())
        })?;
        eprintln!("wrote {}", file.display());
        return Ok(());
    }
    println!(
        "Table {} — {} split\n\n{}",
        cli.table,
        cli.split,
        tables::compare_markdown(&runs, cli.table == 3)
    );
    fit_data::io::write_atomic(&out.join(format!("compare-{stem}.csv")), |w| {
        w.write_all(tables::compare_csv(&runs).as_bytes())
    })?;
    eprintln!("wrote {}/compare-{stem}.csv", out.display());
    Ok(())
}

/// Raw arguments → a validated plan (stage one; `fit_train::eval::plan`).
fn plan(cli: &Cli) -> Result<EvalPlan> {
    let plan = EvalPlan::new(&EvalOptions {
        config: cli.config.clone(),
        checkpoint: cli.checkpoint.clone(),
        baseline: cli.baseline.clone(),
        random_seed: cli.random_seed,
        ks: cli.k.clone(),
        toolkits: cli.toolkit.clone(),
        prep: cli.prep.clone(),
        split: cli.split.clone(),
        table: cli.table,
        out: cli.out.clone(),
        known_parts: cli.known_parts,
        frame: cli.frame,
        place: cli.place,
        select: cli.select,
    })?;
    for note in &plan.notes {
        eprintln!("note: {note}");
    }
    Ok(plan)
}

/// Fails when a k leaves no sample in the split: every sample needs k missing parts and at
/// least one given part.
fn check_ks(ks: &[usize], data: &Dataset, split: Split) -> Result<()> {
    let largest = data.shapes.iter().map(|s| s.num_parts()).max().unwrap_or(0);
    if let Some(&k) = ks.iter().find(|&&k| k >= largest) {
        bail!(
            "--k {k}: no {} shape has more than {k} parts (the largest has {largest}), so no \
             assembly can miss {k} and keep a given part",
            split.name()
        );
    }
    Ok(())
}

/// The earlier table in `file`: `None` when there is none, an error when the file is not a
/// fit-eval table.
fn earlier_table(file: &std::path::Path) -> Result<Option<Vec<tables::Row>>> {
    let Ok(text) = std::fs::read_to_string(file) else {
        return Ok(None);
    };
    match serde_json::from_str::<Vec<tables::Row>>(&text) {
        Ok(rows) => Ok(Some(rows)),
        Err(_) => bail!(
            "{} exists and is not a fit-eval table; move it away or pick another --out",
            file.display()
        ),
    }
}

/// Refuses, unless `--force`, when the earlier table's settings `was` differ from this
/// evaluation's `now` (each sorted and deduplicated here).
fn refuse_other_settings(
    file: &std::path::Path,
    mut was: Vec<String>,
    mut now: Vec<String>,
    force: bool,
) -> Result<()> {
    for v in [&mut was, &mut now] {
        v.sort();
        v.dedup();
    }
    if was != now && !force {
        bail!(
            "{} holds another evaluation ({}); this one is {}: pass --force to replace it, or \
             --out DIR to write elsewhere",
            file.display(),
            was.join(", "),
            now.join(", ")
        );
    }
    Ok(())
}

/// Refuses to replace an earlier table of other settings (its rows' k × toolkit × samples)
/// unless `--force`; the same settings are a re-evaluation and replace it.
fn check_overwrite(file: &std::path::Path, rows: &[tables::Row], force: bool) -> Result<()> {
    let Some(old) = earlier_table(file)? else {
        return Ok(());
    };
    let settings = |rows: &[tables::Row]| rows.iter().map(tables::Row::setting).collect();
    refuse_other_settings(file, settings(&old), settings(rows), force)
}

/// The same refusal as [`check_overwrite`], before anything is evaluated: an earlier Table 1
/// whose k × toolkit pairs differ from the plan's is reported at once instead of after the
/// evaluation (the full check, sample counts included, still runs before writing).
fn precheck_overwrite(
    file: &std::path::Path,
    ks: &[usize],
    kinds: &[ToolkitKind],
    table: u32,
    force: bool,
) -> Result<()> {
    if table != 1 || force {
        return Ok(());
    }
    let Some(old) = earlier_table(file)? else {
        return Ok(());
    };
    let was = old
        .iter()
        .map(|r| format!("k = {} {}", r.k, r.group))
        .collect();
    let now = ks
        .iter()
        .flat_map(|&k| kinds.iter().map(move |t| format!("k = {k} {}", t.name())))
        .collect();
    refuse_other_settings(file, was, now, force)
}

/// Writes `OUT/STEM.json` and `.csv` (after [`check_overwrite`]).
fn write_table(out: &std::path::Path, stem: &str, rows: &[tables::Row], force: bool) -> Result<()> {
    let table_file = out.join(format!("{stem}.json"));
    check_overwrite(&table_file, rows, force)?;
    fit_data::io::write_json(&table_file, &rows)?;
    let csv = tables::csv(rows);
    fit_data::io::write_atomic(&out.join(format!("{stem}.csv")), |w| {
        w.write_all(csv.as_bytes())
    })?;
    Ok(())
}

/// Runs a plan: evaluates, prints the table and writes what was asked (stage two).
fn execute(cli: &Cli, plan: EvalPlan) -> Result<()> {
    let EvalPlan {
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
        notes: _,
    } = plan;
    let data = Dataset::load(&cfg.data.prep, split)
        .with_context(|| format!("loading the {} split", split.name()))?;
    check_ks(&ks, &data, split)?;
    precheck_overwrite(
        &out.join(format!("{stem}.json")),
        &ks,
        &kinds,
        cli.table,
        cli.force,
    )?;
    let (device, name) = fit_train::device::select(cli.device.as_deref())?;
    let loaded;
    let predictor = match &source {
        Source::Random(seed) => Predictor::Random(seed.unwrap_or(cfg.eval.seed)),
        Source::Oracle => Predictor::Oracle,
        Source::Checkpoint(resolved) => {
            if !cli.quiet {
                eprintln!(
                    "checkpoint: {} (epoch {})",
                    resolved.model_file.display(),
                    resolved.epoch
                );
            }
            loaded = fit_train::train::checkpoint::load(resolved, &device)?;
            Predictor::Model(&loaded, &device)
        }
    };
    if !cli.quiet {
        eprintln!(
            "device: {name}; {} split: {} shapes",
            split.name(),
            data.shapes.len()
        );
    }
    let progress = fit_data::cli::progress_bar(
        0,
        !cli.quiet,
        "evaluate [{bar:30}] {pos}/{len} samples ({per_sec}, eta {eta})",
    );
    let run = EvalRun {
        seed: cfg.eval.seed,
        batch_size: cfg.eval.batch_size,
        limit: cli.max_samples,
        known_parts,
        frame,
        placement: cli.place,
        selection: cli.select,
    };
    let mut records: Vec<SampleRecord> = Vec::new();
    for &k in &ks {
        for &kind in &kinds {
            records.extend(evaluate(&predictor, &data.shapes, k, kind, run, &progress));
        }
    }
    progress.finish_and_clear();
    let rows = if cli.table == 3 {
        tables::table3(&records)
    } else {
        tables::table1(&records)
    };
    println!("{title}\n\n{}", tables::markdown(&rows, cli.table == 3));
    write_table(&out, &stem, &rows, cli.force)?;
    if let Some(path) = &cli.dump_predictions {
        dump(path, &records)?;
    }
    if cli.render > 0 && !records.is_empty() {
        let dir = cli.render_dir.clone().unwrap_or_else(|| out.join("render"));
        draw(&data.shapes, &records, cli.render, &dir)?;
    }
    if let Some(png) = &cli.figure2 {
        figure2(&data.shapes, &records, png)?;
    }
    if let Some(png) = &cli.figure2c {
        // The panel is drawn from the first toolkit's k = 1 samples: only those are compared,
        // and only those the ablations evaluate.
        let Some(&kind) = kinds.first() else {
            bail!("--figure2c draws a sample of a toolkit: evaluate with --toolkit");
        };
        let k1: Vec<SampleRecord> = records
            .iter()
            .filter(|r| r.k == 1 && r.toolkit_kind == kind.name())
            .cloned()
            .collect();
        if k1.is_empty() {
            bail!("--figure2c draws a k = 1 sample: evaluate with --k 1");
        }
        let mut ablations = Vec::new();
        for spec in &cli.ablation {
            let Some((name, path)) = spec.split_once('=') else {
                bail!("--ablation {spec}: expected NAME=RUN");
            };
            let resolved = fit_train::train::checkpoint::resolve(std::path::Path::new(path))?;
            if resolved.frame != frame || resolved.known_parts != known_parts {
                bail!(
                    "--ablation {spec}: trained in another frame or task than the checkpoint; \
                     the samples would not compare"
                );
            }
            let model = fit_train::train::checkpoint::load(&resolved, &device)?;
            let predictor = Predictor::Model(&model, &device);
            let hidden = fit_data::cli::progress_bar(0, false, "");
            let theirs = evaluate(&predictor, &data.shapes, 1, kind, run, &hidden);
            if !fit_train::eval::pictures::same_samples(&k1, &theirs) {
                bail!("--ablation {spec}: evaluated other samples than the checkpoint");
            }
            ablations.push((name.to_string(), theirs));
        }
        figure2c(&data.shapes, &k1, &ablations, png)?;
    }
    eprintln!("wrote {}/{stem}.{{json,csv}}", out.display());
    Ok(())
}

/// `--figure2 PNG`: Fig. 2 (a) and (b) by the rule of `pictures::figure2_picks`.
fn figure2(
    shapes: &[fit_data::PreparedShape],
    records: &[SampleRecord],
    png: &std::path::Path,
) -> Result<()> {
    let by_id: std::collections::HashMap<&str, &fit_data::PreparedShape> =
        shapes.iter().map(|s| (s.id.as_str(), s)).collect();
    if !records.iter().any(|r| r.k == 1) {
        bail!("--figure2 draws k = 1 samples: evaluate with --k 1");
    }
    let (img, picked) = fit_train::eval::pictures::figure2(&by_id, records, 360);
    fit_data::io::write_atomic(png, |w| {
        w.write_all(&fit_render::png_bytes(&img).map_err(std::io::Error::other)?)
    })?;
    for p in picked {
        eprintln!("figure 2: {p}");
    }
    eprintln!("drew {}", png.display());
    Ok(())
}

/// `--figure2c PNG`: Fig. 2 (c) by the rule of `pictures::figure2c_pick`.
fn figure2c(
    shapes: &[fit_data::PreparedShape],
    full: &[SampleRecord],
    ablations: &[(String, Vec<SampleRecord>)],
    png: &std::path::Path,
) -> Result<()> {
    use fit_train::eval::pictures;
    let by_id: std::collections::HashMap<&str, &fit_data::PreparedShape> =
        shapes.iter().map(|s| (s.id.as_str(), s)).collect();
    let lists: Vec<&[SampleRecord]> = ablations.iter().map(|(_, r)| r.as_slice()).collect();
    let Some(i) = pictures::figure2c_pick(full, &lists) else {
        bail!(
            "--figure2c: no sample that the checkpoint places right and every ablation picks \
             right and places wrong"
        );
    };
    let named: Vec<(String, &[SampleRecord])> = ablations
        .iter()
        .map(|(n, r)| (n.clone(), r.as_slice()))
        .collect();
    let img = pictures::figure2c(&by_id, full, &named, i, 360)
        .with_context(|| format!("--figure2c: sample {} not in the split", full[i].shape))?;
    fit_data::io::write_atomic(png, |w| {
        w.write_all(&fit_render::png_bytes(&img).map_err(std::io::Error::other)?)
    })?;
    let r = &full[i];
    eprintln!(
        "figure 2 (c): {} missing {:?} ({}, SCD added {:.4}; {})",
        r.shape,
        r.missing,
        r.toolkit_kind,
        r.metrics.scd_added,
        ablations
            .iter()
            .map(|(n, x)| format!("{n} {:.4}", x[i].metrics.scd_added))
            .collect::<Vec<_>>()
            .join(", ")
    );
    eprintln!("drew {}", png.display());
    Ok(())
}

/// `--dump-predictions FILE`: one JSON line per evaluated sample.
fn dump(path: &std::path::Path, records: &[SampleRecord]) -> Result<()> {
    fit_data::io::write_atomic(path, |w| {
        for r in records {
            serde_json::to_writer(&mut *w, r).map_err(std::io::Error::other)?;
            w.write_all(b"\n")?;
        }
        Ok(())
    })?;
    Ok(())
}

/// `--render N`: N evaluated samples spread over the run, as PNGs in `dir`.
fn draw(
    shapes: &[fit_data::PreparedShape],
    records: &[SampleRecord],
    count: usize,
    dir: &std::path::Path,
) -> Result<()> {
    let by_id: std::collections::HashMap<&str, &fit_data::PreparedShape> =
        shapes.iter().map(|s| (s.id.as_str(), s)).collect();
    let n = count.min(records.len());
    for i in 0..n {
        let r = &records[i * records.len() / n];
        let Some(img) = fit_train::eval::pictures::render_sample(&by_id, r, 360) else {
            continue;
        };
        let path = dir.join(format!(
            "{:03}-{}-k{}-{}.png",
            i, r.shape, r.k, r.toolkit_kind
        ));
        fit_data::io::write_atomic(&path, |w| {
            w.write_all(&fit_render::png_bytes(&img).map_err(std::io::Error::other)?)
        })?;
    }
    eprintln!("drew {n} samples in {}", dir.display());
    Ok(())
}

fn run(cli: Cli) -> Result<()> {
    match &cli.command {
        Some(Sub::Table(a)) => return table(a),
        Some(Sub::Fig3b(a)) => {
            print!("{}", fit_train::plot::fig3b_report(&a.runs, &a.out)?);
            eprintln!("wrote {}", a.out.display());
            return Ok(());
        }
        None => {}
    }
    if !cli.compare.is_empty() {
        return compare(&cli);
    }
    let plan = plan(&cli)?;
    execute(&cli, plan)
}

fn main() -> ExitCode {
    fit_data::cli::quiet_broken_pipe();
    fit_train::allocator::tune_for_tensors();
    fit_data::cli::exit_code(run(Cli::parse()))
}
