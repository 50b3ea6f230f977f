//! `fit-complete`: finish a user's half-built assembly from their own box of parts.
//!
//! The given parts keep their meshes and the user's frame and units. Both sets go through the
//! training preparation ([`fit_data::prepare::prepare_meshes_with`]): surface sampling, farthest
//! point sampling, the assembly's normalisation (bounding-box centre to the origin, unit
//! diagonal), PCA canonicalisation. The candidates share the assembly's scale, since a part's
//! size is what tells a leg from a stretcher, but not its placement. The model scores the
//! candidates and predicts their poses in the normalised frame; each chosen candidate's own mesh
//! is then mapped canonical → predicted pose → the user's frame.

pub mod html;

use std::path::Path;

use burn::prelude::Device;
use nalgebra::Vector3;
use serde::Serialize;

use fit_data::axes::UpAxis;

use crate::error::{Error, Result};
use fit_data::canonical::Normalisation;
use fit_data::geometry::{Pose, to_point, to_vec};
use fit_data::import::readers::{EXTENSIONS, MeshFormat, read_parts};
use fit_data::mesh::TriMesh;
use fit_data::prepare::prepare_meshes_with;
use fit_data::prepared::PrepareSettings;
use fit_data::toolkit::{Candidate, Sample};
use fit_model::Model;

use crate::eval::metrics::select_top_k;
use crate::eval::{
    Placement, Predictor, Selection, place_in_slots, predict, select_by_slots, slot_assembly,
};

/// Most parts an assembly may have (the paper's filter).
pub const MAX_PARTS: usize = 20;

/// A named part mesh.
#[derive(Debug, Clone)]
pub struct Part {
    /// Object / group name (or file stem).
    pub name: String,
    /// Its mesh, in the user's frame and units.
    pub mesh: TriMesh,
}

/// How many candidates to add.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum KChoice {
    /// Exactly this many.
    Fixed(usize),
    /// Every candidate scoring above `threshold` (at least one), on the scores it was
    /// calibrated on: the model's, or with the slot bonus (`on` = [`Selection::Slots`]).
    Auto {
        /// The calibrated threshold.
        threshold: f64,
        /// The scores it applies to.
        on: Selection,
    },
}

/// A chosen candidate.
#[derive(Debug, Clone, Serialize)]
pub struct Chosen {
    /// Index in the toolkit.
    pub candidate: usize,
    /// The candidate's name.
    pub name: String,
    /// Its score (sigmoid of the logit).
    pub score: f32,
    /// Rigid motion `[tx, ty, tz, qw, qx, qy, qz]` from where the part was in the toolkit file
    /// to where it goes, in the user's frame and units.
    pub pose: [f32; 7],
    /// How its pose was found: `model` (the network's prediction) or `slot: MOTION of GIVEN`
    /// (a free mirror image or half turn of the identical given part GIVEN; `--place slots`).
    pub placed_by: String,
    /// The mesh at its place.
    #[serde(skip)]
    pub placed: TriMesh,
}

/// The result of a completion.
#[derive(Debug, Clone, Serialize)]
pub struct Completion {
    /// Parts added.
    pub k: usize,
    /// The threshold used with `--k auto`.
    pub threshold: Option<f64>,
    /// Every candidate's score, in toolkit order.
    pub scores: Vec<f32>,
    /// The chosen candidates, best first.
    pub chosen: Vec<Chosen>,
}

fn problem(path: &Path, what: String) -> Error {
    Error::input(path, what.to_string())
}

fn checked(path: &Path, parts: Vec<(String, TriMesh)>) -> Result<Vec<Part>> {
    let mut out = Vec::with_capacity(parts.len());
    for (i, (name, mesh)) in parts.into_iter().enumerate() {
        let name = if name.trim().is_empty() {
            format!("part{i}")
        } else {
            name
        };
        // TriMesh::validate names the problem: no faces, a non-finite coordinate, a bad index,
        // zero area.
        if let Err(e) = mesh.validate() {
            return Err(problem(path, format!("part '{name}': {e}")));
        }
        out.push(Part { name, mesh });
    }
    Ok(out)
}

fn read_objects(path: &Path) -> Result<Vec<(String, TriMesh)>> {
    if !path.is_file() {
        return Err(problem(path, "no such file".into()));
    }
    let format = MeshFormat::of(path);
    if format.is_none() {
        return Err(problem(
            path,
            format!("not a mesh file fit-complete reads ({EXTENSIONS})"),
        ));
    }
    // tobj keeps only vertices that faces use, so a part without faces would silently vanish:
    // look for one in the text first.
    if format == Some(MeshFormat::Obj)
        && let Some(name) = std::fs::read(path)
            .ok()
            .and_then(|b| faceless_object(&String::from_utf8_lossy(&b)))
    {
        return Err(problem(path, format!("part '{name}' has no faces")));
    }
    let objects = read_parts(path)?;
    let objects: Vec<_> = objects
        .into_iter()
        .filter(|(_, m)| !m.vertices.is_empty() || !m.faces.is_empty())
        .collect();
    if objects.is_empty() {
        return Err(problem(
            path,
            "no parts: no faces, or empty (expected one OBJ `o` or `g`, or one glTF mesh node, \
             per part)"
                .into(),
        ));
    }
    Ok(objects)
}

/// The first object or group that has vertices but no faces.
fn faceless_object(text: &str) -> Option<String> {
    let (mut name, mut verts, mut faces) = (None::<String>, 0usize, 0usize);
    let check = |name: &Option<String>, verts: usize, faces: usize| {
        name.clone().filter(|_| verts > 0 && faces == 0)
    };
    for line in text.lines() {
        let line = line.trim_start();
        if let Some(rest) = line.strip_prefix("o ").or_else(|| line.strip_prefix("g ")) {
            if let Some(bad) = check(&name, verts, faces) {
                return Some(bad);
            }
            (name, verts, faces) = (Some(rest.trim().to_string()), 0, 0);
        } else if line.starts_with("v ") {
            verts += 1;
        } else if line.starts_with("f ") {
            faces += 1;
        }
    }
    check(&name, verts, faces)
}

/// Reads the incomplete assembly: one OBJ object or group, or one glTF mesh node, per part, at
/// most [`MAX_PARTS`] (the readers of `fit-data import`).
pub fn read_assembly(path: &Path) -> Result<Vec<Part>> {
    let parts = checked(path, read_objects(path)?)?;
    if parts.len() > MAX_PARTS {
        return Err(problem(
            path,
            format!(
                "{} parts; FiT handles assemblies of at most {MAX_PARTS}",
                parts.len()
            ),
        ));
    }
    Ok(parts)
}

/// Reads the toolkit: one file with one object (OBJ) or mesh node (glTF) per part, or a folder
/// of mesh files (OBJ, STL, PLY, glTF) with one part each (all objects of a file merged, named
/// by the file).
pub fn read_toolkit(path: &Path) -> Result<Vec<Part>> {
    if !path.is_dir() {
        return checked(path, read_objects(path)?);
    }
    let mut files: Vec<_> = std::fs::read_dir(path)
        .map_err(|e| problem(path, e.to_string()))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| MeshFormat::of(p).is_some())
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(problem(
            path,
            format!("no mesh files ({EXTENSIONS}) in this folder"),
        ));
    }
    let mut parts = Vec::with_capacity(files.len());
    for f in files {
        let mut mesh = TriMesh::default();
        for (_, m) in read_objects(&f)? {
            mesh.append(&m);
        }
        let name = f
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        parts.extend(checked(&f, vec![(name, mesh)])?);
    }
    Ok(parts)
}

/// What to complete, and how.
#[derive(Debug, Clone)]
pub struct Request<'a> {
    /// The incomplete assembly's parts, posed, in the user's frame and units.
    pub given: &'a [Part],
    /// The loose candidate parts, same units.
    pub toolkit: &'a [Part],
    /// How many to add.
    pub k: KChoice,
    /// Sampling settings (the run's preparation's).
    pub settings: &'a PrepareSettings,
    /// The toolkit's file, for messages.
    pub toolkit_path: &'a Path,
    /// The user's up axis: the meshes are turned into the training frame (+Y up) before
    /// preparation and the result turned back.
    pub up: UpAxis,
    /// Where the chosen parts go: the predicted poses, or free slots of the assembly's
    /// symmetry for parts identical to a given one ([`fit_data::slots`]).
    pub place: Placement,
    /// How the candidates are ranked: by the model's scores, or with a bonus for a part the
    /// assembly has a free slot for ([`crate::eval::select_by_slots`]).
    pub select: Selection,
}

/// Completes the request's assembly with the model on `device`; the placed meshes and the
/// motions are in the user's frame (their up axis and units).
pub fn complete(model: &Model, device: &Device, request: &Request) -> Result<Completion> {
    let Request {
        given, toolkit, up, ..
    } = request.clone();
    let turned = |parts: &[Part]| -> Vec<Part> {
        parts
            .iter()
            .map(|p| Part {
                name: p.name.clone(),
                mesh: p.mesh.map_vertices(|v| up.to_training(v)),
            })
            .collect()
    };
    let (given, toolkit) = (turned(given), turned(toolkit));
    let turned_request = Request {
        given: &given,
        toolkit: &toolkit,
        ..request.clone()
    };
    let mut done = complete_in_training_frame(model, device, &turned_request)?;
    // Back to the user's frame: M_user = Uᵀ · M · U for the turn U, placed meshes likewise.
    let u = up.matrix();
    for c in &mut done.chosen {
        c.placed = c.placed.map_vertices(|v| up.from_training(v));
        let m = Pose::from_array(&c.pose);
        let t = m.t;
        let t = u.transpose() * Vector3::new(t[0] as f64, t[1] as f64, t[2] as f64);
        c.pose = Pose::from_rotation(&(u.transpose() * m.rotation() * u), t).to_array();
    }
    Ok(done)
}

/// [`complete`] for meshes already in the training frame.
/// A toolkit with at least one candidate and at least k of them.
fn check_toolkit_size(toolkit: &[Part], k: KChoice, toolkit_path: &Path) -> Result<()> {
    if let KChoice::Fixed(n) = k
        && toolkit.len() < n
    {
        return Err(problem(
            toolkit_path,
            format!("{} candidates, fewer than k = {n}", toolkit.len()),
        ));
    }
    if toolkit.is_empty() {
        return Err(problem(toolkit_path, "no candidates".into()));
    }
    Ok(())
}

fn complete_in_training_frame(
    model: &Model,
    device: &Device,
    request: &Request,
) -> Result<Completion> {
    let Request {
        given,
        toolkit,
        k,
        settings,
        toolkit_path,
        ..
    } = request.clone();
    check_toolkit_size(toolkit, k, toolkit_path)?;
    let given_meshes: Vec<TriMesh> = given.iter().map(|p| p.mesh.clone()).collect();
    let norm = Normalisation::of_meshes(&given_meshes);
    let (assembly, _) = prepare_meshes_with("assembly", &given_meshes, settings, &norm);
    let cand_meshes: Vec<TriMesh> = toolkit.iter().map(|p| p.mesh.clone()).collect();
    let (cands, _) = prepare_meshes_with("toolkit", &cand_meshes, settings, &norm);
    let sample = Sample {
        shape: 0,
        missing: vec![],
        toolkit: (0..toolkit.len())
            .map(|part| Candidate {
                shape: 1,
                part,
                correct: false,
            })
            .collect(),
    };
    let shapes = [assembly, cands];
    let (scores, mut poses) = predict(
        &Predictor::Model(model, device),
        &shapes,
        std::slice::from_ref(&sample),
        1,
    )
    .pop()
    .expect("one sample in, one out");
    // The ranking may add the slot bonus; `--k auto` counts on the scores its threshold was
    // calibrated on, whatever the ranking. The slots are worked out only when a rule asks.
    let count_on = match k {
        KChoice::Auto { on, .. } => on,
        KChoice::Fixed(_) => Selection::Model,
    };
    let bonus_needed = request.select == Selection::Slots || count_on == Selection::Slots;
    let assembly = (bonus_needed || request.place == Placement::Slots)
        .then(|| slot_assembly(&shapes, &sample));
    let mut bonus = scores.clone();
    if let Some(a) = assembly.as_ref().filter(|_| bonus_needed) {
        select_by_slots(a, &shapes, &sample, &mut bonus);
    }
    let scores_for = |s: Selection| {
        if s == Selection::Slots {
            &bonus
        } else {
            &scores
        }
    };
    let n = match k {
        KChoice::Fixed(n) => n,
        KChoice::Auto { threshold, on } => {
            crate::eval::calibration::auto_count(scores_for(on), threshold)
        }
    };
    let selected = select_top_k(scores_for(request.select), n);
    let slots = match (&assembly, request.place) {
        (Some(a), Placement::Slots) => place_in_slots(a, &shapes, &sample, &selected, &mut poses),
        _ => vec![None; selected.len()],
    };
    let chosen = selected
        .into_iter()
        .zip(slots)
        .map(|(j, slot)| {
            let motion = user_motion(&norm, &shapes[1].part_poses[j], &poses[j]);
            Chosen {
                candidate: j,
                name: toolkit[j].name.clone(),
                score: scores[j],
                pose: motion.to_array(),
                // The sample's given parts are all of the assembly's, in order.
                placed_by: slot.map_or_else(
                    || "model".to_string(),
                    |s| format!("slot: {} of {}", s.motion.name(), given[s.source].name),
                ),
                placed: toolkit[j]
                    .mesh
                    .map_vertices(|v| motion.apply(std::slice::from_ref(v))[0]),
            }
        })
        .collect();
    Ok(Completion {
        k: n,
        threshold: match k {
            KChoice::Auto { threshold, .. } => Some(threshold),
            KChoice::Fixed(_) => None,
        },
        scores,
        chosen,
    })
}

/// The rigid motion, in the user's frame, of a candidate whose canonical frame is `canonical`
/// (canonical → normalised toolkit frame) and whose predicted pose is `predicted`
/// (canonical → normalised assembly frame): user → normalised → canonical → predicted → user.
pub fn user_motion(norm: &Normalisation, canonical: &Pose, predicted: &Pose) -> Pose {
    let map = |v: Vector3<f64>| -> Vector3<f64> {
        let p = norm.apply(&to_point(v));
        let c = canonical.apply_inverse(&[p])[0];
        let w = predicted.apply(&[c])[0];
        to_vec(&norm.invert(&w))
    };
    // The scale cancels, so the composition is rigid: R = R_pred · R_canonicalᵀ.
    let r = predicted.rotation() * canonical.rotation().transpose();
    Pose::from_rotation(&r, map(Vector3::zeros()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn user_motion_equals_the_pointwise_composition() {
        let norm = Normalisation {
            centre: [10.0, -5.0, 2.0],
            scale: 250.0,
        };
        let canonical = Pose::from_array(&[0.1, 0.2, -0.3, 0.9, 0.1, -0.3, 0.2]);
        let predicted = Pose::from_array(&[-0.2, 0.05, 0.4, 0.5, -0.5, 0.5, 0.5]);
        let motion = user_motion(&norm, &canonical, &predicted);
        for v in [[0.0f32, 0.0, 0.0], [100.0, -20.0, 3.0], [-7.0, 55.0, 12.5]] {
            let direct =
                norm.invert(&predicted.apply(&canonical.apply_inverse(&[norm.apply(&v)]))[0]);
            let composed = motion.apply(&[v])[0];
            for a in 0..3 {
                assert!(
                    (direct[a] - composed[a]).abs() < 1e-2,
                    "{direct:?} vs {composed:?}"
                );
            }
        }
    }
}
