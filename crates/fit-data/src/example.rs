//! `fit-data example`: an incomplete assembly and a box of parts made by the generator, the
//! input `fit-complete` takes, with the answer beside it.
//!
//! The assembly is one procedural item with one part taken away: a part of the largest group
//! of parts sharing a name (a chair's or table's legs, a bookcase's shelves), the last of that
//! group. The box holds that part and `foreign` parts of another item of the same category,
//! shuffled, named `part-1`, `part-2`, … so the names do not give the answer away. The box's
//! parts lie loose on the floor in a row beside the assembly, each turned about the vertical
//! by a seeded angle, as parts out of a box do; `answer.json` gives the rigid motion that puts
//! the right part back (`box_to_place`, comparable with `fit-complete`'s pose).

use std::path::Path;

use nalgebra::{Rotation3, Vector3};
use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::Result;
use crate::error::DataError;
use crate::geometry::{Point, Pose, bbox, to_point, to_vec};
use crate::mesh::{TriMesh, write_obj_objects};
use crate::synth::{Generator, build_with};

/// An example and its answer.
#[derive(Debug, Clone)]
pub struct Example {
    /// The assembly's parts, posed, named `NAME-i` (`leg-1`, …).
    pub given: Vec<(String, TriMesh)>,
    /// The box of parts, shuffled.
    pub toolkit: Vec<(String, TriMesh)>,
    /// What `answer.json` says.
    pub answer: Answer,
}

/// `answer.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Answer {
    /// The part taken away, as it was named in the assembly.
    pub missing: String,
    /// Its name in the box.
    pub toolkit_name: String,
    /// Its index in the box (0-based).
    pub toolkit_index: usize,
    /// Where the example came from.
    pub generator: String,
    /// The category.
    pub category: String,
    /// The generator's seed.
    pub seed: u64,
    /// The item's index.
    pub item: usize,
    /// The item the foreign parts come from.
    pub foreign_item: usize,
    /// The rigid motion `[tx, ty, tz, qw, qx, qy, qz]` from the right part's place in the box
    /// to its place in the assembly.
    pub box_to_place: [f32; 7],
}

/// Names with a running number per name: `leg, leg, seat` → `leg-1, leg-2, seat-1`.
fn numbered(parts: Vec<(String, TriMesh)>) -> Vec<(String, TriMesh)> {
    let mut seen = std::collections::HashMap::<String, usize>::new();
    parts
        .into_iter()
        .map(|(n, m)| {
            let i = seen.entry(n.clone()).or_default();
            *i += 1;
            (format!("{n}-{i}"), m)
        })
        .collect()
}

/// Builds the example (see the module docs).
pub fn example(
    generator: Generator,
    category: &str,
    seed: u64,
    item: usize,
    foreign: usize,
) -> Result<Example> {
    let parts = build_with(generator, category, item, seed)?.parts();
    if parts.len() < 2 {
        return Err(DataError::Invalid(format!(
            "{category} item {item} (seed {seed}) has {} part(s): nothing to take away",
            parts.len()
        )));
    }
    // The largest group of same-named parts (ties: the first in order); its last part.
    let mut counts: Vec<(String, usize)> = Vec::new();
    for (n, _) in &parts {
        match counts.iter_mut().find(|(c, _)| c == n) {
            Some((_, k)) => *k += 1,
            None => counts.push((n.clone(), 1)),
        }
    }
    let group = &counts
        .iter()
        .fold(&counts[0], |best, c| if c.1 > best.1 { c } else { best })
        .0;
    let at = parts
        .iter()
        .rposition(|(n, _)| n == group)
        .expect("the group is one of the parts' names");
    let mut given = numbered(parts);
    let (missing, missing_mesh) = given.remove(at);

    let foreign_item = item + 1;
    let mut others = build_with(generator, category, foreign_item, seed)?.parts();
    let mut rng = ChaCha8Rng::seed_from_u64(crate::prepare::stable_hash(&[
        b"example",
        category.as_bytes(),
        &seed.to_le_bytes(),
        &(item as u64).to_le_bytes(),
    ]));
    others.shuffle(&mut rng);
    let mut boxed: Vec<(bool, TriMesh)> = vec![(true, missing_mesh)];
    boxed.extend(others.into_iter().take(foreign).map(|(_, m)| (false, m)));
    boxed.shuffle(&mut rng);
    let toolkit_index = boxed.iter().position(|(right, _)| *right).unwrap_or(0);
    let (laid, motions) = lay_out(&given, boxed.into_iter().map(|(_, m)| m), &mut rng);
    let toolkit: Vec<(String, TriMesh)> = laid
        .into_iter()
        .enumerate()
        .map(|(i, m)| (format!("part-{}", i + 1), m))
        .collect();
    let box_to_place = motions[toolkit_index].to_array();
    let answer = Answer {
        missing,
        toolkit_name: toolkit[toolkit_index].0.clone(),
        toolkit_index,
        generator: format!("{generator:?}").to_lowercase(),
        category: category.to_string(),
        seed,
        item,
        foreign_item,
        box_to_place,
    };
    Ok(Example {
        given,
        toolkit,
        answer,
    })
}

/// Lays `parts` on the floor of the assembly (its lowest point) in a row along +x beyond its
/// bounding box, each turned about the vertical through its own centre by a seeded angle.
/// Returns the laid parts and, for each, the rigid motion back to where it was.
fn lay_out(
    assembly: &[(String, TriMesh)],
    parts: impl Iterator<Item = TriMesh>,
    rng: &mut ChaCha8Rng,
) -> (Vec<TriMesh>, Vec<Pose>) {
    let all: Vec<Point> = assembly
        .iter()
        .flat_map(|(_, m)| m.vertices.iter().copied())
        .collect();
    let (lo, hi) = if all.is_empty() {
        ([0.0; 3], [0.0; 3])
    } else {
        bbox(&all)
    };
    let diagonal = (to_vec(&hi) - to_vec(&lo)).norm();
    let gap = 0.1 * diagonal;
    let mut x = hi[0] as f64 + 2.0 * gap;
    let (mut laid, mut back) = (Vec::new(), Vec::new());
    for part in parts {
        if part.vertices.is_empty() {
            laid.push(part);
            back.push(Pose::IDENTITY);
            continue;
        }
        let angle = rng.random_range(0.0..std::f64::consts::TAU);
        let turn = *Rotation3::from_axis_angle(&Vector3::y_axis(), angle).matrix();
        let (plo, phi) = bbox(&part.vertices);
        let centre = (to_vec(&plo) + to_vec(&phi)) / 2.0;
        let turned: Vec<Vector3<f64>> = part
            .vertices
            .iter()
            .map(|v| turn * (to_vec(v) - centre))
            .collect();
        let min = turned
            .iter()
            .fold(Vector3::repeat(f64::INFINITY), |m, v| m.inf(v));
        let max = turned
            .iter()
            .fold(Vector3::repeat(f64::NEG_INFINITY), |m, v| m.sup(v));
        // Its new centre: the next place in the row, resting on the floor, level with the
        // assembly's middle in z.
        let at = Vector3::new(
            x - min.x,
            lo[1] as f64 - min.y,
            (lo[2] as f64 + hi[2] as f64) / 2.0,
        );
        x += max.x - min.x + gap;
        laid.push(TriMesh {
            vertices: turned.iter().map(|v| to_point(v + at)).collect(),
            ..part
        });
        // Box → place: p = Rᵀ (q − at) + centre.
        let rt = turn.transpose();
        back.push(Pose::from_rotation(&rt, centre - rt * at));
    }
    (laid, back)
}

impl Example {
    /// Writes `DIR/assembly.obj`, `DIR/toolkit.obj` and `DIR/answer.json`.
    pub fn write(&self, dir: &Path) -> Result<()> {
        write_obj_objects(&dir.join("assembly.obj"), &self.given)?;
        write_obj_objects(&dir.join("toolkit.obj"), &self.toolkit)?;
        crate::io::write_json(&dir.join("answer.json"), &self.answer)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_chair_loses_its_last_leg_and_the_box_holds_it() {
        let ex = example(Generator::V2, "chair", 0, 3, 5).unwrap();
        let whole = build_with(Generator::V2, "chair", 3, 0).unwrap().parts();
        assert_eq!(ex.given.len() + 1, whole.len());
        assert_eq!(ex.toolkit.len(), 6);
        // The box's right part is the removed mesh, bit for bit.
        let removed = whole
            .iter()
            .find(|(_, m)| !ex.given.iter().any(|(_, g)| g.vertices == m.vertices))
            .unwrap();
        // The box's part, moved back by the answer's motion, is the removed mesh.
        let back = Pose::from_array(&ex.answer.box_to_place);
        let boxed = &ex.toolkit[ex.answer.toolkit_index].1;
        assert_eq!(boxed.faces, removed.1.faces);
        for (b, r) in back.apply(&boxed.vertices).iter().zip(&removed.1.vertices) {
            assert!(
                (0..3).all(|a| (b[a] - r[a]).abs() < 1e-4),
                "{b:?} against {r:?}"
            );
        }
        // Every part of the box lies beside the assembly, none inside its box.
        let all: Vec<Point> = ex
            .given
            .iter()
            .flat_map(|(_, m)| m.vertices.clone())
            .collect();
        let (lo, hi) = bbox(&all);
        for (name, m) in &ex.toolkit {
            let (plo, _) = bbox(&m.vertices);
            assert!(plo[0] > hi[0], "{name} overlaps the assembly");
            assert!((plo[1] - lo[1]).abs() < 1e-4, "{name} is not on the floor");
        }
        assert!(ex.answer.missing.starts_with(&removed.0));
        // Deterministic.
        let again = example(Generator::V2, "chair", 0, 3, 5).unwrap();
        assert_eq!(again.answer.toolkit_index, ex.answer.toolkit_index);
    }

    #[test]
    fn numbering_runs_per_name() {
        let m = TriMesh::default();
        let names: Vec<String> = numbered(vec![
            ("leg".into(), m.clone()),
            ("seat".into(), m.clone()),
            ("leg".into(), m),
        ])
        .into_iter()
        .map(|(n, _)| n)
        .collect();
        assert_eq!(names, ["leg-1", "seat-1", "leg-2"]);
    }
}
