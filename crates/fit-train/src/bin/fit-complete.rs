//! `fit-complete --model chair --assembly partial.obj --toolkit parts.obj [--k N | --k auto] --out DIR`
//! (or `--checkpoint RUN`, a training run)
//!
//! Finishes a half-built assembly from a box of loose parts and writes `DIR/completed.obj`,
//! `DIR/completed.glb` (for Blender and other tools), `DIR/completion.json`,
//! `DIR/completion.png` and `DIR/completion.html` (a 3-D view that opens offline).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Result, bail};
use clap::Parser;
use serde::Serialize;

use fit_data::frame::Frame;
use fit_data::glb::{GlbPart, write_glb};
use fit_data::mesh::{TriMesh, write_obj_objects};
use fit_data::prepared::{Manifest, PrepareSettings};
use fit_render::{Item, Rgb, Scene};
use fit_train::complete::html::{self, Role, ViewPart};
use fit_train::complete::{Completion, KChoice, Request, complete, read_assembly, read_toolkit};
use fit_train::eval::{Placement, Selection};

/// Complete an assembly with a trained FiT model.
#[derive(Parser)]
#[command(name = "fit-complete", version)]
struct Cli {
    /// A model folder: a bundled model's name (chair, table, storage: looked up in FIT_MODELS,
    /// then share/fit-rs/models beside the binary, then the checkout's models/) or a path.
    #[arg(
        long,
        required_unless_present = "checkpoint",
        conflicts_with = "checkpoint"
    )]
    model: Option<String>,
    /// A training run instead of a model folder: the run folder (its best epoch) or a
    /// RUN/checkpoint/model-E.bpk file.
    #[arg(long)]
    checkpoint: Option<PathBuf>,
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
    /// Points per part [default: the model's, as it was trained].
    #[arg(long)]
    points: Option<usize>,
    /// Use a model trained in the complete shape's frame (`train.frame = "shape"`), which sees
    /// a user's assembly in another frame than it learnt in and places parts worse; without
    /// it such a model is refused.
    #[arg(long)]
    allow_other_frame: bool,
    /// The up axis of the user's meshes: y (the training data's, PartNet's), -y, z (Blender's
    /// default export, many CAD tools), -z, x, -x. The meshes are turned into the training
    /// frame and the result turned back: completed.obj and the poses are in the user's frame.
    #[arg(long, default_value = "y")]
    up: fit_data::axes::UpAxis,
    /// Where the chosen parts go: `slots` (a part identical to a given one, such as a fourth
    /// leg, goes to the free mirror image or half turn of that part nearest the model's
    /// prediction; any other part where the model puts it) or `model` (every part where the
    /// model puts it).
    #[arg(long, default_value = "slots")]
    place: Placement,
    /// How the candidates are ranked: `model` (the model's scores) or `slots` (a part that
    /// matches a given one and has a free place in the assembly, such as a fourth leg, is put
    /// ahead of parts that do not).
    #[arg(long, default_value = "slots")]
    select: Selection,
    /// Device (cpu, ndarray, wgpu, …); default: BURN_DEVICE, else cpu.
    #[arg(long)]
    device: Option<String>,
    /// No messages besides errors.
    #[arg(long)]
    quiet: bool,
}

#[derive(Serialize)]
struct Report<'a> {
    /// The model folder or checkpoint file.
    model: String,
    epoch: usize,
    device: String,
    assembly: String,
    given: Vec<String>,
    toolkit: Vec<String>,
    #[serde(flatten)]
    completion: &'a Completion,
}

/// A model with what using it needs: how parts are sampled, the frame, the `--k auto` cut.
struct Loaded {
    model: fit_model::Model,
    /// The model folder or checkpoint file, for messages and the report.
    label: String,
    epoch: usize,
    settings: PrepareSettings,
    frame: Frame,
    /// The `--k auto` threshold and the scores it was calibrated on.
    threshold: Option<(f64, Selection)>,
}

/// `--model` or `--checkpoint`, loaded on `device`.
fn load(cli: &Cli, device: &burn::prelude::Device) -> Result<Loaded> {
    let mut loaded = if let Some(name) = &cli.model {
        let dir = fit_train::bundle::find(name)?;
        let b = fit_train::bundle::load(&dir, device)?;
        Loaded {
            label: dir.display().to_string(),
            epoch: b.card.epoch,
            settings: b.card.prepare.clone(),
            frame: b.card.frame,
            threshold: b
                .card
                .calibration
                .as_ref()
                .map(|c| (c.threshold, c.selection)),
            model: b.model,
        }
    } else {
        let path = cli
            .checkpoint
            .as_ref()
            .expect("clap requires --model or --checkpoint");
        let resolved = fit_train::train::checkpoint::resolve(path)?;
        let model = fit_train::train::checkpoint::load(&resolved, device)?;
        // The run's preparation settings, so the user's parts are sampled as the training
        // data was; a run whose prepared data is gone needs --points.
        let config = resolved.run.join("config.toml");
        let from_run = fit_train::config::Config::load(&config)
            .map_err(anyhow::Error::from)
            .and_then(|c| {
                Ok(Manifest::read(&c.data.prep, fit_data::partnet::Split::Train)?.settings)
            });
        let settings = match (from_run, cli.points) {
            (Ok(s), _) => s,
            (Err(_), Some(_)) => PrepareSettings::defaults(),
            (Err(e), None) => bail!(
                "{}: the run's prepared data says how many points a part gets ({e:#}); give --points N",
                config.display()
            ),
        };
        Loaded {
            label: resolved.model_file.display().to_string(),
            epoch: resolved.epoch,
            settings,
            frame: resolved.frame,
            threshold: fit_train::eval::calibration::read(&resolved.run)
                .ok()
                .map(|c| (c.threshold, c.selection)),
            model,
        }
    };
    if let Some(n) = cli.points {
        loaded.settings.points_per_part = n;
        loaded.settings.dense_points = 10 * n;
    }
    if loaded.frame != Frame::Given {
        let message = format!(
            "{}: trained in the complete shape's frame (train.frame = \"shape\"); fit-complete \
             can only normalise by the given parts, so its poses will be off",
            loaded.label
        );
        if !cli.allow_other_frame {
            bail!("{message} (--allow-other-frame to use it anyway)");
        }
        if !cli.quiet {
            eprintln!("warning: {message}");
        }
    }
    Ok(loaded)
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

/// Writes `OUT/completed.obj`, `completed.glb`, `completion.json`, `completion.png` and
/// `completion.html`.
fn write_outputs(
    cli: &Cli,
    loaded: &Loaded,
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
        model: loaded.label.clone(),
        epoch: loaded.epoch,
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
    let mut view: Vec<ViewPart> = given
        .iter()
        .map(|p| ViewPart {
            name: p.name.clone(),
            role: Role::Given,
            mesh: p.mesh.clone(),
        })
        .collect();
    view.extend(done.chosen.iter().map(|c| ViewPart {
        name: c.name.clone(),
        role: Role::Added(c.score),
        mesh: c.placed.clone(),
    }));
    view.extend(
        toolkit
            .iter()
            .enumerate()
            .filter(|(j, _)| !done.chosen.iter().any(|c| c.candidate == *j))
            .map(|(j, p)| ViewPart {
                name: p.name.clone(),
                role: Role::Other(done.scores[j]),
                mesh: p.mesh.clone(),
            }),
    );
    let title = format!(
        "{}: {} given part(s), {} added",
        cli.assembly
            .file_name()
            .map_or("assembly".into(), |n| n.to_string_lossy().into_owned()),
        given.len(),
        done.chosen.len()
    );
    // completed.glb: the given and added parts in the page's colours.
    let glb: Vec<GlbPart> = view
        .iter()
        .zip(html::colours(&view))
        .filter(|(p, _)| !matches!(p.role, Role::Other(_)))
        .map(|(p, c)| GlbPart::from_srgb(p.name.clone(), p.mesh.clone(), c))
        .collect();
    write_glb(&cli.out.join("completed.glb"), &glb)?;
    let html_path = cli.out.join("completion.html");
    fit_data::io::write_atomic(&html_path, |w| {
        w.write_all(html::page(&view, cli.up, &title).as_bytes())
    })?;
    let png_path = cli.out.join("completion.png");
    fit_data::io::write_atomic(&png_path, |w| {
        w.write_all(&fit_render::png_bytes(&png).map_err(std::io::Error::other)?)
    })?;
    Ok(())
}

fn run(cli: Cli) -> Result<()> {
    let (device, name) = fit_train::device::select(cli.device.as_deref())?;
    let fixed = match cli.k.as_str() {
        "auto" => None,
        n => match n.parse::<usize>() {
            Ok(n) if n > 0 => Some(n),
            _ => bail!("--k {n}: expected a positive number or `auto`"),
        },
    };
    let loaded = load(&cli, &device)?;
    let given = read_assembly(&cli.assembly)?;
    let toolkit = read_toolkit(&cli.toolkit)?;
    let k = match (fixed, loaded.threshold) {
        (Some(n), _) => KChoice::Fixed(n),
        (None, Some((threshold, on))) => KChoice::Auto { threshold, on },
        (None, None) => bail!(
            "{}: no `--k auto` calibration with this model; give --k N",
            loaded.label
        ),
    };
    if !cli.quiet {
        eprintln!(
            "device: {name}; model {} (epoch {}); {} given parts, {} candidates",
            loaded.label,
            loaded.epoch,
            given.len(),
            toolkit.len()
        );
    }
    let done = complete(
        &loaded.model,
        &device,
        &Request {
            given: &given,
            toolkit: &toolkit,
            k,
            settings: &loaded.settings,
            toolkit_path: &cli.toolkit,
            up: cli.up,
            place: cli.place,
            select: cli.select,
        },
    )?;

    write_outputs(&cli, &loaded, &name, &given, &toolkit, &done)?;
    if let Some(t) = done.threshold {
        println!("k = auto: threshold {t:.3} → {} part(s)", done.k);
    }
    for c in &done.chosen {
        println!(
            "added '{}' (toolkit #{}, score {:.3}) at [{}], placed by {}",
            c.name,
            c.candidate,
            c.score,
            c.pose.map(|v| format!("{v:.4}")).join(", "),
            c.placed_by
        );
    }
    println!(
        "wrote {}/{{completed.obj, completed.glb, completion.json, completion.png, completion.html}}",
        cli.out.display()
    );
    Ok(())
}

fn main() -> ExitCode {
    fit_data::cli::quiet_broken_pipe();
    fit_train::allocator::tune_for_tensors();
    fit_data::cli::exit_code(run(Cli::parse()))
}
