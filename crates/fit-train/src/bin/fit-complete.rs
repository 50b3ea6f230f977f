//! `fit-complete --checkpoint RUN --assembly partial.obj --toolkit parts.obj [--k N | --k auto] --out DIR`
//!
//! Finishes a half-built assembly from a box of loose parts and writes `DIR/completed.obj`,
//! `DIR/completion.json` and `DIR/completion.png`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Result, bail};
use clap::Parser;
use serde::Serialize;

use fit_data::mesh::{TriMesh, write_obj_objects};
use fit_data::prepared::{Manifest, PrepareSettings};
use fit_render::{Item, Rgb, Scene};
use fit_train::complete::{Completion, KChoice, Request, complete, read_assembly, read_toolkit};

/// Complete an assembly with a trained FiT model.
#[derive(Parser)]
#[command(name = "fit-complete", version)]
struct Cli {
    /// A run folder (its best epoch) or a RUN/checkpoint/model-E.bpk file.
    #[arg(long)]
    checkpoint: PathBuf,
    /// The incomplete assembly: one OBJ object (`o`) or group (`g`) per part, posed.
    #[arg(long)]
    assembly: PathBuf,
    /// The candidate parts: one OBJ with an object per part, or a folder of OBJ files.
    #[arg(long)]
    toolkit: PathBuf,
    /// How many parts to add, or `auto` (the threshold calibrated on the validation split).
    #[arg(long, default_value = "1")]
    k: String,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Points per part [default: the run's prepared data, else 1000].
    #[arg(long)]
    points: Option<usize>,
    /// The up axis of the user's meshes: y (the training data's, PartNet's), -y, z (Blender's
    /// default export, many CAD tools), -z, x, -x. The meshes are turned into the training
    /// frame and the result turned back: completed.obj and the poses are in the user's frame.
    #[arg(long, default_value = "y")]
    up: fit_data::axes::UpAxis,
    /// Device (cpu, ndarray, wgpu, …); default: BURN_DEVICE, else cpu.
    #[arg(long)]
    device: Option<String>,
    /// No messages besides errors.
    #[arg(long)]
    quiet: bool,
}

#[derive(Serialize)]
struct Report<'a> {
    checkpoint: String,
    epoch: usize,
    device: String,
    assembly: String,
    given: Vec<String>,
    toolkit: Vec<String>,
    #[serde(flatten)]
    completion: &'a Completion,
}

/// The run's preparation settings (so the user's parts are sampled as the training data was).
fn settings(run: &std::path::Path, points: Option<usize>) -> PrepareSettings {
    let from_run = fit_train::config::Config::load(&run.join("config.toml"))
        .ok()
        .and_then(|c| Manifest::read(&c.data.prep, fit_data::partnet::Split::Train).ok())
        .map(|m| m.settings);
    let mut s = from_run.unwrap_or_else(PrepareSettings::defaults);
    if let Some(n) = points {
        s.points_per_part = n;
        s.dense_points = 10 * n;
    }
    s
}

fn picture(given: &[TriMesh], added: &[TriMesh]) -> fit_render::RgbImage {
    let grey = Rgb([170, 170, 170]);
    let mut partial = Scene::new();
    let mut full = Scene::new();
    for m in given {
        let item = Item::Mesh {
            vertices: m.vertices.clone(),
            triangles: m.faces.clone(),
            colour: grey,
        };
        partial.push(item.clone());
        full.push(item);
    }
    for m in added {
        full.push(Item::Mesh {
            vertices: m.vertices.clone(),
            triangles: m.faces.clone(),
            colour: Rgb([60, 170, 80]),
        });
    }
    fit_render::sheet::sheet(
        &[
            (partial.render(400, 400), "given parts".into()),
            (
                full.render(400, 400),
                format!("completed (+{} in green)", added.len()),
            ),
        ],
        2,
    )
}

/// Writes `OUT/completed.obj`, `completion.json` and `completion.png`.
fn write_outputs(
    cli: &Cli,
    resolved: &fit_train::train::checkpoint::Resolved,
    name: &str,
    given: &[fit_train::complete::Part],
    toolkit: &[fit_train::complete::Part],
    done: &Completion,
) -> Result<()> {
    std::fs::create_dir_all(&cli.out).map_err(|e| anyhow::anyhow!("{}: {e}", cli.out.display()))?;
    let mut objects: Vec<(String, TriMesh)> = given
        .iter()
        .map(|p| (p.name.clone(), p.mesh.clone()))
        .collect();
    objects.extend(
        done.chosen
            .iter()
            .map(|c| (c.name.clone(), c.placed.clone())),
    );
    write_obj_objects(&cli.out.join("completed.obj"), &objects)?;
    let report = Report {
        checkpoint: resolved.model_file.display().to_string(),
        epoch: resolved.epoch,
        device: name.to_string(),
        assembly: cli.assembly.display().to_string(),
        given: given.iter().map(|p| p.name.clone()).collect(),
        toolkit: toolkit.iter().map(|p| p.name.clone()).collect(),
        completion: done,
    };
    fit_data::io::write_json(&cli.out.join("completion.json"), &report)?;
    // Drawn in the training frame, so the user's up axis is up in the picture whatever axis
    // their files use (the renderer's view is +Y up).
    let upright = |m: &TriMesh| m.map_vertices(|v| cli.up.to_training(v));
    let png = picture(
        &given.iter().map(|p| upright(&p.mesh)).collect::<Vec<_>>(),
        &done
            .chosen
            .iter()
            .map(|c| upright(&c.placed))
            .collect::<Vec<_>>(),
    );
    let png_path = cli.out.join("completion.png");
    fit_data::io::write_atomic(&png_path, |w| {
        w.write_all(&fit_render::png_bytes(&png).map_err(std::io::Error::other)?)
    })?;
    Ok(())
}

fn run(cli: Cli) -> Result<()> {
    let (device, name) =
        fit_train::device::select(cli.device.as_deref()).map_err(anyhow::Error::msg)?;
    let resolved = fit_train::train::checkpoint::resolve(&cli.checkpoint)?;
    let k = match cli.k.as_str() {
        "auto" => KChoice::Auto(fit_train::eval::calibration::read(&resolved.run)?.threshold),
        n => match n.parse::<usize>() {
            Ok(n) if n > 0 => KChoice::Fixed(n),
            _ => bail!("--k {n}: expected a positive number or `auto`"),
        },
    };
    let given = read_assembly(&cli.assembly)?;
    let toolkit = read_toolkit(&cli.toolkit)?;
    let model = fit_train::train::checkpoint::load(&resolved, &device)?;
    let settings = settings(&resolved.run, cli.points);
    if !cli.quiet {
        eprintln!(
            "device: {name}; checkpoint {} (epoch {}); {} given parts, {} candidates",
            resolved.model_file.display(),
            resolved.epoch,
            given.len(),
            toolkit.len()
        );
    }
    let done = complete(
        &model,
        &device,
        &Request {
            given: &given,
            toolkit: &toolkit,
            k,
            settings: &settings,
            toolkit_path: &cli.toolkit,
            up: cli.up,
        },
    )?;

    write_outputs(&cli, &resolved, &name, &given, &toolkit, &done)?;
    if let Some(t) = done.threshold {
        println!("k = auto: threshold {t:.3} → {} part(s)", done.k);
    }
    for c in &done.chosen {
        println!(
            "added '{}' (toolkit #{}, score {:.3}) at [{}]",
            c.name,
            c.candidate,
            c.score,
            c.pose.map(|v| format!("{v:.4}")).join(", ")
        );
    }
    println!(
        "wrote {}/{{completed.obj, completion.json, completion.png}}",
        cli.out.display()
    );
    Ok(())
}

fn main() -> ExitCode {
    fit_train::allocator::tune_for_tensors();
    fit_data::cli::exit_code(run(Cli::parse()))
}
