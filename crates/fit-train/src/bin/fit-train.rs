//! `fit-train --config configs/chair.toml [--set KEY=VALUE …] [--resume] [--device cpu | --devices cuda:0,cuda:1]`
//! `fit-train export --run RUN --out models/chair …`: a run as a model folder for fit-complete.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Parser;

use fit_train::config::Config;
use fit_train::train::engine::{RunOptions, train};

/// Train FiT on prepared data.
#[derive(Parser)]
#[command(name = "fit-train", version, subcommand_negates_reqs = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// TOML configuration (required to train; optional with --bench-step / --bench-eval,
    /// whose default is the paper's model).
    #[arg(long, required_unless_present_any = ["bench_step", "bench_eval"])]
    config: Option<PathBuf>,
    /// Time the train step at the paper's sizes instead of training; prints one JSON line.
    #[arg(long, conflicts_with = "bench_eval")]
    bench_step: bool,
    /// Time evaluation (k = 1, original toolkit, metrics included) at the paper's sizes:
    /// 16 random 11-part assemblies, each part missing in turn; prints one JSON line.
    #[arg(long)]
    bench_eval: bool,
    /// Assemblies per benchmarked step (--bench-step, default 8) or forward pass
    /// (--bench-eval, default 32, fit-eval's).
    #[arg(long)]
    batch: Option<usize>,
    /// Timed steps or evaluation repeats (after one warm-up).
    #[arg(long, default_value_t = 5)]
    steps: usize,
    /// Points per part in the benchmark.
    #[arg(long, default_value_t = 1000)]
    points: usize,
    /// Override a config value, e.g. `--set loss.symmetry=0 --set train.out=runs/no-sym`
    /// (repeatable; dotted keys, TOML values). The run's config.toml records the result.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Continue from the run's last checkpoint.
    #[arg(long)]
    resume: bool,
    /// Start afresh in a run folder that already holds checkpoints, deleting them and the
    /// replaced run's evaluations (`eval/`); without it, such a folder is refused: resume it or
    /// pick another `train.out`.
    #[arg(long, conflicts_with = "resume")]
    force: bool,
    /// With --resume: accept settings that differ from the run's recorded config.toml (each is
    /// printed and noted in it); without it a resume with other [data], [loss] or [train]
    /// settings is refused. A different [model] is always refused.
    #[arg(long, requires = "resume")]
    allow_changes: bool,
    /// Device, or a comma-separated list for data-parallel training (cpu, ndarray, wgpu[:N],
    /// cuda:N, …; e.g. cuda:0,cuda:1); default: BURN_DEVICE, else cpu.
    #[arg(long, visible_alias = "devices")]
    device: Option<String>,
    /// With several devices, use burn-train's DDP strategy (replicas with all-reduced gradients)
    /// instead of the multi-device one (gradients gathered on the first device).
    #[arg(long)]
    ddp: bool,
    /// No progress bars or per-epoch lines.
    #[arg(long)]
    quiet: bool,
    /// Print the effective configuration (the file with its --set overrides and every default
    /// filled in) as TOML, and exit without training: what `scripts/table.sh` compares to
    /// find a finished run of the same training.
    #[arg(long, conflicts_with_all = ["bench_step", "bench_eval", "resume", "force"])]
    print_config: bool,
}

#[derive(clap::Subcommand)]
enum Command {
    /// Write a run's best checkpoint as a model folder (weights as safetensors, a card with
    /// the given figures, the config), the form `fit-complete --model` reads.
    Export(ExportArgs),
}

#[derive(clap::Args)]
struct ExportArgs {
    /// The training run.
    #[arg(long)]
    run: PathBuf,
    /// The model folder to write (e.g. models/chair).
    #[arg(long)]
    out: PathBuf,
    /// The card's name [default: the folder's name].
    #[arg(long, default_value = "")]
    name: String,
    /// The recipe's config file, as the card names it.
    #[arg(long)]
    recipe: String,
    /// The training data's generator (v1, v2).
    #[arg(long)]
    generator: String,
    /// The code commit.
    #[arg(long)]
    commit: String,
    /// The machine the figures were measured on.
    #[arg(long)]
    machine: String,
    /// The weights' licence.
    #[arg(long, default_value = "MIT OR Apache-2.0 (the project's)")]
    licence: String,
    /// `SET|COMMAND|TABLE.json`: a fit-eval table of this run, what it was measured on and
    /// the command (repeatable).
    #[arg(long = "figures", value_name = "SET|COMMAND|JSON")]
    figures: Vec<String>,
    /// Write over an existing model folder.
    #[arg(long)]
    replace: bool,
}

fn export(a: ExportArgs) -> Result<()> {
    let figures = a
        .figures
        .iter()
        .map(|f| {
            let (set, rest) = f
                .split_once('|')
                .context(format!("--figures {f}: expected SET|COMMAND|JSON"))?;
            let (command, path) = rest
                .rsplit_once('|')
                .context(format!("--figures {f}: expected SET|COMMAND|JSON"))?;
            Ok((set.to_string(), command.to_string(), PathBuf::from(path)))
        })
        .collect::<Result<Vec<_>>>()?;
    let plan = fit_train::bundle::ExportPlan {
        run: a.run,
        out: a.out,
        name: a.name,
        recipe: a.recipe,
        generator: a.generator,
        commit: a.commit,
        machine: a.machine,
        licence: a.licence,
        figures,
        replace: a.replace,
    };
    let (device, _) = fit_train::device::select(None)?;
    let card = fit_train::bundle::export(&plan, &device)?;
    println!(
        "wrote {} (model '{}', {}, epoch {}, {} figure set(s))",
        plan.out.display(),
        card.name,
        card.category,
        card.epoch,
        card.figures.len()
    );
    Ok(())
}

/// The config file at `path` with the `--set` overrides applied, and its effective text.
fn read_config(path: &Path, sets: &[String]) -> Result<(Config, String)> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    Ok(Config::parse_with_overrides(&text, path, sets)?)
}

fn run(cli: Cli) -> Result<()> {
    if let Some(Command::Export(a)) = cli.command {
        return export(a);
    }
    if cli.print_config {
        let path = cli
            .config
            .as_ref()
            .context("--print-config needs --config")?;
        let (cfg, _) = read_config(path, &cli.set)?;
        print!("{}", cfg.to_toml()?);
        return Ok(());
    }
    let (devices, name) = fit_train::device::select_list(cli.device.as_deref())?;
    let device = devices[0].clone();
    if cli.bench_step || cli.bench_eval {
        let (model, loss) = match &cli.config {
            Some(path) => {
                let (cfg, _) = read_config(path, &cli.set)?;
                (cfg.model, cfg.loss)
            }
            None => (
                fit_model::FitConfig::default(),
                fit_model::LossConfig::default(),
            ),
        };
        let report = if cli.bench_eval {
            let report = fit_train::bench::bench_eval(
                &model,
                &device,
                16,
                cli.points.max(1),
                cli.batch.unwrap_or(32).max(1),
                cli.steps.max(1),
            );
            serde_json::to_string(&report)?
        } else {
            let report = fit_train::bench::bench_step(
                &model,
                &loss,
                &device,
                cli.batch.unwrap_or(8).max(1),
                cli.steps.max(1),
                cli.points.max(1),
            );
            serde_json::to_string(&report)?
        };
        println!("{report}");
        return Ok(());
    }
    // A training on several CPU workers shares the cores with rayon's pool (the benchmarks
    // run on the first device only): cut the pool to the workers' share, unless the user
    // sized it (the numbers do not depend on it).
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let pool = match std::env::var_os("RAYON_NUM_THREADS") {
        None => fit_train::device::cpu_pool_threads(&name, cores),
        Some(_) => None,
    };
    if let Some(threads) = pool {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build_global()
            .context("sizing rayon's thread pool")?;
    }
    let config = cli
        .config
        .clone()
        .expect("clap requires --config without --bench-step / --bench-eval");
    let (cfg, text) = read_config(&config, &cli.set)?;
    let earlier = fit_train::train::checkpoint::model_epochs(&cfg.train.out);
    if let (Some(last), false, false) = (earlier.last(), cli.resume, cli.force) {
        anyhow::bail!(
            "{}: already holds a run (checkpoints up to epoch {last}); continue it with --resume, \
             replace it with --force, or set another train.out",
            cfg.train.out.display()
        );
    }
    if !cli.quiet {
        let strategy = match (devices.len(), cli.ddp) {
            (1, _) => "single device".to_string(),
            (n, false) => format!("data-parallel over {n} devices, gradients summed on the first"),
            (n, true) => format!("DDP over {n} devices, gradients all-reduced"),
        };
        let pool = pool.map_or(String::new(), |n| {
            format!(", rayon pool of {n} of {cores} cores")
        });
        eprintln!(
            "device: {name} ({devices:?}, {strategy}{pool}); output: {}",
            cfg.train.out.display()
        );
    }
    let report = train(
        &cfg,
        &text,
        &devices,
        &RunOptions {
            resume: cli.resume,
            allow_changes: cli.allow_changes,
            progress: !cli.quiet,
            stop_after: 0,
            ddp: cli.ddp,
        },
    )?;
    if let Some(last) = report.epochs.last() {
        let best = fit_train::train::checkpoint::best(&report.out)
            .map(|e| {
                fit_train::train::checkpoint::file(&report.out, "model", e)
                    .display()
                    .to_string()
            })
            .unwrap_or_else(|| "none".into());
        println!(
            "trained {} epochs; last validation MA {:.3} PA {:.3}; best checkpoint: {best} (evaluate with --checkpoint {})",
            last.epoch,
            last.val.ma,
            last.val.pa,
            report.out.display()
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    fit_data::cli::quiet_broken_pipe();
    fit_train::allocator::tune_for_tensors();
    fit_data::cli::exit_code(run(Cli::parse()))
}
