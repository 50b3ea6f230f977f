//! Builds a PartNet hierarchy and its meshes, then writes them in PartNet's layout.

use std::path::Path;

use crate::Result;
use crate::mesh::TriMesh;
use crate::partnet::{Meta, Node};

/// A node to build: a group of children, or a leaf part made of one or more meshes (PartNet
/// leaves may cover several `objs`).
#[derive(Debug, Clone)]
pub enum Spec {
    /// An inner node.
    Group {
        /// Machine name.
        name: String,
        /// Children.
        children: Vec<Spec>,
    },
    /// A part.
    Leaf {
        /// Machine name.
        name: String,
        /// Its meshes, one OBJ each.
        meshes: Vec<TriMesh>,
    },
}

/// An inner node.
pub fn group(name: &str, children: Vec<Spec>) -> Spec {
    Spec::Group {
        name: name.to_string(),
        children,
    }
}

/// A part of one mesh.
pub fn leaf(name: &str, mesh: TriMesh) -> Spec {
    Spec::Leaf {
        name: name.to_string(),
        meshes: vec![mesh],
    }
}

/// A part made of several meshes.
pub fn leaf_multi(name: &str, meshes: Vec<TriMesh>) -> Spec {
    Spec::Leaf {
        name: name.to_string(),
        meshes,
    }
}

/// `chair_back` → `Chair Back`.
fn text_of(name: &str) -> String {
    name.split('_')
        .map(|w| {
            let mut c = w.chars();
            c.next()
                .map(|f| f.to_uppercase().chain(c).collect::<String>())
                .unwrap_or_default()
        })
        .collect::<Vec<_>>()
        .join(" ")
}

impl Spec {
    /// Number of leaves.
    pub fn leaf_count(&self) -> usize {
        match self {
            Spec::Group { children, .. } => children.iter().map(Spec::leaf_count).sum(),
            Spec::Leaf { .. } => 1,
        }
    }

    /// The leaves in depth-first order: each part's name and its meshes merged.
    pub fn parts(&self) -> Vec<(String, TriMesh)> {
        fn walk(s: &Spec, out: &mut Vec<(String, TriMesh)>) {
            match s {
                Spec::Group { children, .. } => children.iter().for_each(|c| walk(c, out)),
                Spec::Leaf { name, meshes } => {
                    let mut merged = TriMesh::default();
                    meshes.iter().for_each(|m| merged.append(m));
                    out.push((name.clone(), merged));
                }
            }
        }
        let mut out = Vec::new();
        walk(self, &mut out);
        out
    }

    /// Drops groups that ended up with no leaves.
    fn prune(self) -> Option<Spec> {
        match self {
            Spec::Group { name, children } => {
                let children: Vec<Spec> = children.into_iter().filter_map(Spec::prune).collect();
                (!children.is_empty()).then_some(Spec::Group { name, children })
            }
            leaf => Some(leaf),
        }
    }

    /// Assigns node ids and obj names: returns the PartNet node and the `(obj name, mesh)` list.
    pub fn finish(self) -> (Node, Vec<(String, TriMesh)>) {
        fn walk(s: Spec, next_id: &mut i64, objs: &mut Vec<(String, TriMesh)>) -> Node {
            let id = *next_id;
            *next_id += 1;
            match s {
                Spec::Group { name, children } => {
                    let children: Vec<Node> = children
                        .into_iter()
                        .map(|c| walk(c, next_id, objs))
                        .collect();
                    let all = children.iter().flat_map(|c| c.objs.clone()).collect();
                    Node {
                        text: text_of(&name),
                        name,
                        id,
                        objs: all,
                        children,
                    }
                }
                Spec::Leaf { name, meshes } => {
                    let names: Vec<String> = meshes
                        .into_iter()
                        .map(|m| {
                            let n = format!("new-{}", objs.len());
                            objs.push((n.clone(), m));
                            n
                        })
                        .collect();
                    Node {
                        text: text_of(&name),
                        name,
                        id,
                        objs: names,
                        children: Vec::new(),
                    }
                }
            }
        }
        let mut objs = Vec::new();
        let root = self.prune().unwrap_or(Spec::Group {
            name: "empty".into(),
            children: vec![],
        });
        let node = walk(root, &mut 0, &mut objs);
        (node, objs)
    }
}

/// Writes one shape in PartNet's layout under `dir/<anno_id>/`, its meshes turned from the
/// generator's +Y-up frame into a frame whose up axis is `up`.
pub fn write_shape(
    dir: &Path,
    anno_id: &str,
    category: &str,
    root: Spec,
    up: crate::axes::UpAxis,
) -> Result<()> {
    let shape_dir = dir.join(anno_id);
    let (node, objs) = root.finish();
    for (name, mesh) in &objs {
        let mesh = mesh.map_vertices(|p| up.from_training(p));
        mesh.write_obj(&shape_dir.join("objs").join(format!("{name}.obj")), name)?;
    }
    crate::io::write_json(&shape_dir.join("result_after_merging.json"), &vec![node])?;
    let meta = Meta {
        model_cat: crate::partnet::category_file_name(category),
        anno_id: anno_id.to_string(),
        model_id: None,
    };
    crate::io::write_json(&shape_dir.join("meta.json"), &meta)
}
