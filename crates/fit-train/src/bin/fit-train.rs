//! `fit-train --config configs/chair.toml [--resume] [--device cpu]`

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Parser;

use fit_train::config::Config;
use fit_train::training::{RunOptions, best_dir, train};

/// Train FiT on prepared data.
#[derive(Parser)]
#[command(name = "fit-train", version, about)]
struct Cli {
    /// TOML configuration.
    #[arg(long)]
    config: PathBuf,
    /// Continue from the run's last checkpoint.
    #[arg(long)]
    resume: bool,
    /// Device (cpu, flex, ndarray); default: BURN_DEVICE, else cpu.
    #[arg(long)]
    device: Option<String>,
    /// No progress bars or per-epoch lines.
    #[arg(long)]
    quiet: bool,
}

fn run(cli: Cli) -> Result<()> {
    let text = std::fs::read_to_string(&cli.config).with_context(|| format!("reading {}", cli.config.display()))?;
    let cfg = Config::parse(&text, &cli.config)?;
    let (device, name) = fit_train::device::select(cli.device.as_deref()).map_err(anyhow::Error::msg)?;
    if !cli.quiet {
        eprintln!("device: {name} ({device:?}); output: {}", cfg.train.out.display());
    }
    let report = train(&cfg, &text, &device, &RunOptions { resume: cli.resume, progress: !cli.quiet, stop_after: 0 })?;
    if let Some(last) = report.epochs.last() {
        println!("trained {} epochs; last validation MA {:.3} PA {:.3}; best checkpoint: {}", last.epoch, last.val.ma, last.val.pa, best_dir(&report.out).display());
    }
    Ok(())
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
