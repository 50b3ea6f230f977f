//! `fit-data`: make procedural assemblies, prepare PartNet-layout data, print statistics.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};

use fit_data::partnet::Split;
use fit_data::prepare::{PrepareOptions, prepare};
use fit_data::prepared::{Dataset, PrepareSettings};

/// Data tools of fit-rs: procedural PartNet-layout furniture, preparation, statistics.
#[derive(Parser)]
#[command(name = "fit-data", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Write procedural assemblies in PartNet's release layout.
    Synth(SynthArgs),
    /// Prepare a PartNet-layout folder: sampled, canonicalised parts as .npz per shape.
    Prepare(PrepareArgs),
    /// Turn real furniture (a folder per item of part meshes, or a file per item whose
    /// objects / nodes are the parts: OBJ, STL, PLY, glTF/GLB) into PartNet's layout.
    Import(ImportArgs),
    /// Write an incomplete procedural assembly and a box of parts (the input of
    /// fit-complete) with the answer: DIR/{assembly.obj, toolkit.obj, answer.json}.
    Example(ExampleArgs),
    /// Print statistics of a prepared folder.
    Stats {
        /// Prepared folder.
        prep: PathBuf,
        /// Instead of the per-split statistics: how much each folder looks like real
        /// furniture (parts per item, identical parts, leaning and oblique members, aspect
        /// ratios, mirror asymmetry), PREP first and these beside it, all splits pooled.
        #[arg(long, num_args = 1.., value_name = "PREP")]
        compare: Vec<PathBuf>,
    },
}

/// `fit-data synth`.
#[derive(Args)]
struct SynthArgs {
    /// chair, table or lamp (generator v1); chair, table or storage (generator v2).
    #[arg(long)]
    category: String,
    /// v1: the first generator (straight members, exact mirror images; every procedural table
    /// of docs/results.md); v2: furniture closer to real flat-pack furniture (docs/data.md).
    #[arg(long, default_value = "v1")]
    generator: fit_data::synth::Generator,
    /// Number of shapes.
    #[arg(long, default_value_t = 100)]
    count: usize,
    /// Seed; the same seed gives the same files.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output folder (PartNet root).
    #[arg(long)]
    out: PathBuf,
    /// Also draw a contact sheet of the first 16 generated shapes to this PNG.
    #[arg(long)]
    preview: Option<PathBuf>,
    /// Up axis of the written meshes: y (PartNet's and the training frame's), -y, z, -z,
    /// x, -x. Other than y, the files are test data for a user's models in that
    /// convention (train on y).
    #[arg(long, default_value = "y")]
    up: fit_data::axes::UpAxis,
}

/// `fit-data example`.
#[derive(Args)]
struct ExampleArgs {
    /// chair, table or storage (v2); chair, table or lamp (v1).
    #[arg(long)]
    category: String,
    /// The generator.
    #[arg(long, default_value = "v2")]
    generator: fit_data::synth::Generator,
    /// The generator's seed (the training data's is 0: use another for an unseen item).
    #[arg(long, default_value_t = 7)]
    seed: u64,
    /// Which item of that seed.
    #[arg(long, default_value_t = 0)]
    item: usize,
    /// Parts of another item put in the box beside the missing one.
    #[arg(long, default_value_t = 5)]
    foreign: usize,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
}

fn example(a: ExampleArgs) -> Result<()> {
    let ex = fit_data::example::example(a.generator, &a.category, a.seed, a.item, a.foreign)?;
    ex.write(&a.out)?;
    println!(
        "wrote {}/{{assembly.obj, toolkit.obj, answer.json}}: {} given parts, {} in the box; \
         missing '{}' (the box's {})",
        a.out.display(),
        ex.given.len(),
        ex.toolkit.len(),
        ex.answer.missing,
        ex.answer.toolkit_name
    );
    Ok(())
}

/// `fit-data import`.
#[derive(Args)]
struct ImportArgs {
    /// The items: DIR/ITEM/ folders (one file whose objects or nodes are the parts, or one
    /// file a part) or DIR/ITEM.EXT files (objects or nodes are the parts).
    #[arg(long)]
    input: PathBuf,
    /// The category written (chair, table, storage, …; PartNet's spelling in the files).
    #[arg(long)]
    category: String,
    /// The PartNet-layout folder to write (then: fit-data prepare --partnet OUT).
    #[arg(long)]
    out: PathBuf,
    /// The files' up axis: y, -y, z, -z, x, -x (glTF is Y-up by its specification).
    #[arg(long, default_value = "y")]
    up: fit_data::axes::UpAxis,
    /// The files' length unit: m, dm, cm, mm, in, ft or metres per unit (glTF is metres).
    #[arg(long, default_value = "m")]
    unit: String,
    /// Items with more parts are skipped.
    #[arg(long, default_value_t = fit_data::MAX_PARTS)]
    max_parts: usize,
    /// Parts with more triangles are skipped (with their item).
    #[arg(long, default_value_t = 1_000_000)]
    max_faces: usize,
    /// test: every item in the test split (real furniture to evaluate on); auto: a seeded
    /// 70/20/10 split.
    #[arg(long, default_value = "test")]
    split: String,
    /// Replace items already in OUT.
    #[arg(long)]
    force: bool,
}

/// `fit-data prepare`.
#[derive(Args)]
struct PrepareArgs {
    /// PartNet root (folders <anno_id>/ with result_after_merging.json, objs/, meta.json).
    #[arg(long)]
    partnet: PathBuf,
    /// Category (chair, table, lamp, ... as in meta.json's model_cat, any case).
    #[arg(long)]
    category: String,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Split files folder [default: PARTNET/train_val_test_split].
    #[arg(long)]
    splits: Option<PathBuf>,
    /// Points per part after farthest point sampling.
    #[arg(long, default_value_t = fit_data::DEFAULT_POINTS_PER_PART)]
    points: usize,
    /// Dense surface samples per part before FPS [default: 10 × points].
    #[arg(long)]
    dense_points: Option<usize>,
    /// Keep shapes with more than this many parts (the paper's k in (k, 20]).
    #[arg(long, default_value_t = 1)]
    k_max: usize,
    /// Keep shapes with at most this many parts.
    #[arg(long, default_value_t = fit_data::MAX_PARTS)]
    max_parts: usize,
    /// Parts closer than this (normalised units) are in contact.
    #[arg(long, default_value_t = fit_data::relations::DEFAULT_CONTACT_THRESHOLD)]
    contact_threshold: f32,
    /// Seed of sampling and of the fallback 70/20/10 split.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Recompute shapes that are already prepared.
    #[arg(long)]
    force: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Synth(args) => synth(args),
        Command::Prepare(args) => prepare_folder(args),
        Command::Import(args) => import(args),
        Command::Example(args) => example(args),
        Command::Stats { prep, compare } if compare.is_empty() => stats(&prep),
        Command::Stats { prep, compare } => realism(&prep, &compare),
    }
}

fn synth(a: SynthArgs) -> Result<()> {
    let splits =
        fit_data::synth::generate_with(a.generator, &a.category, a.count, a.seed, &a.out, a.up)?;
    if let Some(png) = a.preview {
        let mut ids: Vec<String> = splits.iter().flatten().cloned().collect();
        ids.sort();
        ids.truncate(16);
        let sheet = fit_data::preview::contact_sheet(&a.out, &ids, 4, 240)?;
        let bytes =
            fit_render::png_bytes(&sheet).map_err(|e| anyhow::anyhow!("{}: {e}", png.display()))?;
        fit_data::io::write_atomic(&png, |w| w.write_all(&bytes))?;
        println!("drew {} shapes in {}", ids.len(), png.display());
    }
    println!(
        "wrote {} {} shapes to {} (train {}, val {}, test {})",
        a.count,
        a.category,
        a.out.display(),
        splits[0].len(),
        splits[1].len(),
        splits[2].len()
    );
    Ok(())
}

fn prepare_folder(a: PrepareArgs) -> Result<()> {
    let settings = PrepareSettings {
        points_per_part: a.points,
        dense_points: a.dense_points.unwrap_or(10 * a.points),
        min_parts_exclusive: a.k_max,
        max_parts: a.max_parts,
        contact_threshold: a.contact_threshold,
        seed: a.seed,
        ..PrepareSettings::defaults()
    };
    let opts = PrepareOptions {
        partnet: a.partnet.clone(),
        category: a.category.clone(),
        out: a.out.clone(),
        split_dir: a.splits,
        settings,
        force: a.force,
        progress: !a.quiet,
    };
    let report = prepare(&opts)
        .with_context(|| format!("preparing {} from {}", a.category, a.partnet.display()))?;
    for (split, r) in &report.splits {
        let skipped: usize = r.skip_counts.values().sum();
        let reasons: Vec<String> = r
            .skip_counts
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect();
        println!(
            "{:>5}: {} prepared, {} reused, {} skipped{}",
            split.name(),
            r.prepared,
            r.reused,
            skipped,
            if reasons.is_empty() {
                String::new()
            } else {
                format!(" ({})", reasons.join(", "))
            }
        );
    }
    for line in &report.unreadable_meta {
        eprintln!("skipped folder: {line}");
    }
    println!("split: {}", report.split_source);
    println!(
        "{} semantic classes; output in {}",
        report.classes,
        a.out.display()
    );
    Ok(())
}

fn import(a: ImportArgs) -> Result<()> {
    use fit_data::import::{ImportOptions, ImportSplit, import, unit_in_metres};
    let split = match a.split.as_str() {
        "test" => ImportSplit::Test,
        "auto" => ImportSplit::Auto,
        other => anyhow::bail!("--split {other}: expected test or auto"),
    };
    let opts = ImportOptions {
        up: a.up,
        metres_per_unit: unit_in_metres(&a.unit)?,
        max_parts: a.max_parts,
        max_faces: a.max_faces,
        split,
        force: a.force,
        ..ImportOptions::new(&a.input, &a.category, &a.out)
    };
    let report = import(&opts)?;
    for s in &report.skipped {
        eprintln!("skipped ({}): {}", s.reason, s.detail);
    }
    let counts: Vec<String> = report
        .skip_counts()
        .iter()
        .map(|(k, v)| format!("{k} {v}"))
        .collect();
    let parts: usize = report.items.iter().map(|(_, p)| p).sum();
    println!(
        "imported {} items ({parts} parts) into {}; skipped {}{}",
        report.items.len(),
        a.out.display(),
        report.skipped.len(),
        if counts.is_empty() {
            String::new()
        } else {
            format!(" ({})", counts.join(", "))
        }
    );
    Ok(())
}

/// `fit-data stats PREP --compare OTHER…`: the realism statistics side by side.
fn realism(prep: &std::path::Path, others: &[PathBuf]) -> Result<()> {
    let mut columns = Vec::new();
    for dir in std::iter::once(&prep.to_path_buf()).chain(others) {
        let splits = Split::ALL
            .iter()
            .map(|&split| {
                Dataset::load(dir, split).with_context(|| {
                    format!("loading the {} split of {}", split.name(), dir.display())
                })
            })
            .collect::<Result<Vec<_>>>()?;
        columns.push((dir.display().to_string(), fit_data::stats::realism(&splits)));
    }
    print!("{}", fit_data::stats::render_realism(&columns));
    Ok(())
}

fn stats(prep: &std::path::Path) -> Result<()> {
    let mut stdout = std::io::stdout().lock();
    for split in Split::ALL {
        let data = Dataset::load(prep, split)
            .with_context(|| format!("loading the {} split of {}", split.name(), prep.display()))?;
        let text = fit_data::stats::render(&fit_data::stats::split_stats(&data));
        // A closed pipe (`| head`) ends the output quietly instead of panicking.
        if let Err(e) = std::io::Write::write_all(&mut stdout, text.as_bytes()) {
            if e.kind() == std::io::ErrorKind::BrokenPipe {
                return Ok(());
            }
            return Err(e.into());
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    fit_data::cli::quiet_broken_pipe();
    fit_data::cli::exit_code(run(Cli::parse()))
}
