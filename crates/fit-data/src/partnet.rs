//! PartNet's release layout, read and written:
//!
//! ```text
//! DIR/<anno_id>/result_after_merging.json   hierarchy: nodes {text, name, id, objs, children}
//! DIR/<anno_id>/result.json                 same format (used when the merged file is absent)
//! DIR/<anno_id>/objs/<obj>.obj              one triangle mesh per obj name
//! DIR/<anno_id>/meta.json                   {model_cat, anno_id, ...}
//! DIR/train_val_test_split/<Cat>.{train,val,test}.json   [{anno_id, ...}, ...]
//! ```
//!
//! The finest level of the hierarchy, the leaves, are the parts; a part's semantic label is the
//! path of `name`s from the root, joined by `/`.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::{DataError, Result};

/// A node of PartNet's part hierarchy.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Node {
    /// Human-readable label, e.g. `"Chair Back"`.
    #[serde(default)]
    pub text: String,
    /// Machine label, e.g. `"chair_back"`.
    pub name: String,
    /// Node id, unique within the shape.
    #[serde(default)]
    pub id: i64,
    /// Mesh names (without `.obj`) under `objs/` covered by this node.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub objs: Vec<String>,
    /// Child nodes; none for a leaf.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub children: Vec<Node>,
}

/// A leaf of the hierarchy: one part.
#[derive(Debug, Clone, PartialEq)]
pub struct Leaf {
    /// Path of names from the root, e.g. `chair/chair_base/regular_leg_base/leg`.
    pub label: String,
    /// Mesh names of this part (merged into one mesh).
    pub objs: Vec<String>,
    /// The leaf's node id.
    pub node_id: i64,
}

/// The hierarchy files tried, in order.
pub const HIERARCHY_FILES: [&str; 2] = ["result_after_merging.json", "result.json"];

/// Reads a shape's hierarchy (`result_after_merging.json`, else `result.json`).
pub fn read_hierarchy(shape_dir: &Path) -> Result<Vec<Node>> {
    let path = HIERARCHY_FILES
        .iter()
        .map(|f| shape_dir.join(f))
        .find(|p| p.is_file())
        .ok_or_else(|| {
            DataError::json(
                shape_dir.join(HIERARCHY_FILES[0]),
                "missing (and no result.json either)",
            )
        })?;
    let roots: Vec<Node> = crate::io::read_json(&path)?;
    if roots.is_empty() {
        return Err(DataError::json(&path, "hierarchy has no root node"));
    }
    Ok(roots)
}

/// The leaves of a hierarchy in depth-first order.
pub fn leaves(roots: &[Node]) -> Vec<Leaf> {
    fn walk(node: &Node, prefix: &str, out: &mut Vec<Leaf>) {
        let label = if prefix.is_empty() {
            node.name.clone()
        } else {
            format!("{prefix}/{}", node.name)
        };
        if node.children.is_empty() {
            out.push(Leaf {
                label,
                objs: node.objs.clone(),
                node_id: node.id,
            });
        } else {
            node.children.iter().for_each(|c| walk(c, &label, out));
        }
    }
    let mut out = Vec::new();
    roots.iter().for_each(|r| walk(r, "", &mut out));
    out
}

/// `meta.json` of a shape (only the fields used here; others are ignored).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Meta {
    /// Category as PartNet spells it, e.g. `"Chair"`.
    pub model_cat: String,
    /// Annotation id (a string in PartNet; numbers are accepted).
    #[serde(deserialize_with = "string_or_number")]
    pub anno_id: String,
    /// ShapeNet model id, when known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_id: Option<String>,
}

fn string_or_number<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> std::result::Result<String, D::Error> {
    match serde_json::Value::deserialize(d)? {
        serde_json::Value::String(s) => Ok(s),
        serde_json::Value::Number(n) => Ok(n.to_string()),
        other => Err(serde::de::Error::custom(format!(
            "expected a string or number, got {other}"
        ))),
    }
}

/// Reads `meta.json`.
pub fn read_meta(shape_dir: &Path) -> Result<Meta> {
    crate::io::read_json(&shape_dir.join("meta.json"))
}

/// The three dataset splits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    /// Training split.
    Train,
    /// Validation split.
    Val,
    /// Test split.
    Test,
}

impl Split {
    /// All splits in order.
    pub const ALL: [Split; 3] = [Split::Train, Split::Val, Split::Test];

    /// `train`, `val` or `test`.
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Val => "val",
            Split::Test => "test",
        }
    }
}

impl std::str::FromStr for Split {
    type Err = DataError;
    fn from_str(s: &str) -> Result<Split> {
        match s {
            "train" => Ok(Split::Train),
            "val" => Ok(Split::Val),
            "test" => Ok(Split::Test),
            _ => Err(DataError::Invalid(format!(
                "unknown split '{s}' (expected train, val or test)"
            ))),
        }
    }
}

/// PartNet's 24 categories as its files spell them (`StorageFurniture.test.json`).
pub const PARTNET_CATEGORIES: [&str; 24] = [
    "Bag",
    "Bed",
    "Bottle",
    "Bowl",
    "Chair",
    "Clock",
    "Dishwasher",
    "Display",
    "Door",
    "Earphone",
    "Faucet",
    "Hat",
    "Keyboard",
    "Knife",
    "Lamp",
    "Laptop",
    "Microwave",
    "Mug",
    "Refrigerator",
    "Scissors",
    "StorageFurniture",
    "Table",
    "TrashCan",
    "Vase",
];

/// PartNet's spelling of a category in file names: `chair` → `Chair`, and a multi-word one
/// in any spelling (`storagefurniture`, `storage_furniture`, `StorageFurniture`, or the
/// generator's `storage`) → `StorageFurniture`. Case, `_`, `-` and spaces are ignored when
/// matching PartNet's categories; any other name gets each word capitalised and joined
/// (`garden_bench` → `GardenBench`), its inner capitals kept.
pub fn category_file_name(category: &str) -> String {
    let squashed: String = category
        .chars()
        .filter(|c| !matches!(c, '_' | '-' | ' '))
        .flat_map(char::to_lowercase)
        .collect();
    if squashed == "storage" {
        return "StorageFurniture".to_string();
    }
    if let Some(known) = PARTNET_CATEGORIES
        .iter()
        .find(|k| k.to_lowercase() == squashed)
    {
        return known.to_string();
    }
    category
        .split(['_', '-', ' '])
        .filter(|w| !w.is_empty())
        .map(|w| {
            let mut c = w.chars();
            c.next()
                .map(|f| f.to_uppercase().chain(c).collect::<String>())
                .unwrap_or_default()
        })
        .collect()
}

/// Whether a `meta.json` `model_cat` names `category` (in any of the spellings
/// [`category_file_name`] accepts).
pub fn same_category(model_cat: &str, category: &str) -> bool {
    category_file_name(model_cat) == category_file_name(category)
}

/// Path of a split file.
pub fn split_file(split_dir: &Path, category: &str, split: Split) -> PathBuf {
    split_dir.join(format!(
        "{}.{}.json",
        category_file_name(category),
        split.name()
    ))
}

#[derive(Deserialize)]
#[serde(untagged)]
enum SplitEntry {
    Object {
        #[serde(deserialize_with = "string_or_number")]
        anno_id: String,
    },
    Id(#[serde(deserialize_with = "string_or_number")] String),
}

/// Reads the split files of a category: `Some([train, val, test])` ids when all three files
/// exist, `None` when none does; an error when only some exist or one cannot be parsed.
pub fn read_splits(split_dir: &Path, category: &str) -> Result<Option<[Vec<String>; 3]>> {
    let files = Split::ALL.map(|s| split_file(split_dir, category, s));
    let present = files.iter().filter(|f| f.is_file()).count();
    if present == 0 {
        return Ok(None);
    }
    if present < 3 {
        let missing = files.iter().find(|f| !f.is_file()).expect("one is missing");
        return Err(DataError::io(
            missing,
            std::io::Error::new(
                std::io::ErrorKind::NotFound,
                "split file missing (the other splits exist)",
            ),
        ));
    }
    let mut out: [Vec<String>; 3] = Default::default();
    for (i, f) in files.iter().enumerate() {
        let entries: Vec<SplitEntry> = crate::io::read_json(f)?;
        out[i] = entries
            .into_iter()
            .map(|e| match e {
                SplitEntry::Object { anno_id } | SplitEntry::Id(anno_id) => anno_id,
            })
            .collect();
    }
    Ok(Some(out))
}

/// Writes the split files of a category (PartNet format: a list of `{anno_id, model_cat}`).
pub fn write_splits(split_dir: &Path, category: &str, ids: &[Vec<String>; 3]) -> Result<()> {
    for (split, list) in Split::ALL.iter().zip(ids) {
        let entries: Vec<serde_json::Value> = list
            .iter()
            .map(|id| serde_json::json!({"anno_id": id, "model_cat": category_file_name(category)}))
            .collect();
        crate::io::write_json(&split_file(split_dir, category, *split), &entries)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn multi_word_categories_find_partnets_split_files() {
        for spelling in [
            "StorageFurniture",
            "storagefurniture",
            "storage_furniture",
            "storage",
        ] {
            assert_eq!(
                category_file_name(spelling),
                "StorageFurniture",
                "{spelling}"
            );
        }
        assert_eq!(category_file_name("chair"), "Chair");
        assert_eq!(category_file_name("TRASH_CAN"), "TrashCan");
        assert_eq!(category_file_name("garden_bench"), "GardenBench");
        assert_eq!(
            split_file(Path::new("s"), "storagefurniture", Split::Test),
            Path::new("s/StorageFurniture.test.json")
        );
        assert!(same_category("StorageFurniture", "storage"));
        assert!(!same_category("Table", "chair"));
    }

    #[test]
    fn leaves_and_labels_from_a_partnet_hierarchy() {
        let json = r#"[{"text":"Chair","name":"chair","id":0,"objs":["a","b","c"],"children":[
            {"text":"Chair Seat","name":"chair_seat","id":1,"children":[
                {"text":"Seat Surface","name":"seat_surface","id":2,"objs":["a","b"]}]},
            {"text":"Leg","name":"leg","id":3,"objs":["c"]}]}]"#;
        let roots: Vec<Node> = serde_json::from_str(json).unwrap();
        let l = leaves(&roots);
        assert_eq!(l.len(), 2);
        assert_eq!(l[0].label, "chair/chair_seat/seat_surface");
        assert_eq!(l[0].objs, vec!["a", "b"]);
        assert_eq!(l[1].label, "chair/leg");
        assert_eq!(l[1].node_id, 3);
    }

    #[test]
    fn meta_accepts_numeric_ids_and_splits_round_trip() {
        let m: Meta =
            serde_json::from_str(r#"{"model_cat":"Chair","anno_id":39057,"extra":1}"#).unwrap();
        assert_eq!(m.anno_id, "39057");
        let dir = tempfile::tempdir().unwrap();
        assert!(read_splits(dir.path(), "chair").unwrap().is_none());
        let ids = [vec!["1".to_string(), "2".into()], vec!["3".into()], vec![]];
        write_splits(dir.path(), "chair", &ids).unwrap();
        assert!(dir.path().join("Chair.train.json").is_file());
        assert_eq!(read_splits(dir.path(), "chair").unwrap().unwrap(), ids);
        std::fs::remove_file(dir.path().join("Chair.val.json")).unwrap();
        let err = read_splits(dir.path(), "chair").unwrap_err().to_string();
        assert!(err.contains("Chair.val.json"), "{err}");
    }

    #[test]
    fn missing_hierarchy_names_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let err = read_hierarchy(dir.path()).unwrap_err().to_string();
        assert!(err.contains("result_after_merging.json"), "{err}");
        std::fs::write(dir.path().join("result.json"), "[{\"name\": 3}]").unwrap();
        let err = read_hierarchy(dir.path()).unwrap_err().to_string();
        assert!(
            err.contains("result.json") && err.contains("invalid JSON"),
            "{err}"
        );
    }
}
