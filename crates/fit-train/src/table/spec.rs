//! A table's variants as a TOML file (`configs/tables/N.toml`): what is trained (each variant
//! a name and `--set` overrides of the base config) and how it is scored (fit-eval's table,
//! the k values, the toolkits, the references).

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::TableError;

/// One table: `configs/tables/NAME.toml`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableSpec {
    /// One line on what the table compares.
    pub title: String,
    /// fit-eval's `--table`: 1 (k × toolkit) or 3 (k = 2, identical vs non-identical pairs).
    pub eval_table: u32,
    /// The k values evaluated (`--k` replaces them).
    pub ks: Vec<usize>,
    /// The toolkits evaluated.
    pub toolkits: Vec<String>,
    /// References evaluated beside the variants: `random` (drawn once per seed with
    /// `--seeds`) and `oracle`.
    #[serde(default)]
    pub references: Vec<String>,
    /// A figure drawn from the runs: `fig3a` (the paper's Fig. 3(a)).
    #[serde(default)]
    pub figure: Option<String>,
    /// The variants, in the table's order.
    #[serde(rename = "variant")]
    pub variants: Vec<VariantSpec>,
}

/// One row of a table: a name and the `--set` overrides that make it (none: the config as is).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VariantSpec {
    /// The run's name (its folder in `OUT/tableN/`).
    pub name: String,
    /// `KEY=VALUE` overrides, as `fit-train --set` takes them.
    #[serde(default)]
    pub set: Vec<String>,
}

/// The folder of the shipped tables, `configs/tables/` under `root`.
pub fn dir(root: &Path) -> PathBuf {
    root.join("configs").join("tables")
}

impl TableSpec {
    /// Parses a table's TOML; `file` names it in errors.
    pub fn parse(text: &str, file: &Path) -> Result<TableSpec, TableError> {
        let spec: TableSpec = toml::from_str(text).map_err(|e| TableError::Spec {
            file: file.to_path_buf(),
            problem: e.to_string().trim_end().replace('\n', " "),
        })?;
        spec.validate().map_err(|problem| TableError::Spec {
            file: file.to_path_buf(),
            problem,
        })?;
        Ok(spec)
    }

    /// The table named `name` (`1`, `3a`, …) in `dir`, or an error listing the tables there.
    pub fn load(dir: &Path, name: &str) -> Result<TableSpec, TableError> {
        let file = dir.join(format!("{name}.toml"));
        match std::fs::read_to_string(&file) {
            Ok(text) => Self::parse(&text, &file),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound && !dir.is_dir() => {
                Err(TableError::io(
                    dir,
                    "no such folder (run fit-eval table from the repository)",
                ))
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Err(TableError::UnknownTable {
                name: name.to_string(),
                known: names(dir).join(", "),
            }),
            Err(e) => Err(TableError::io(&file, e)),
        }
    }

    fn validate(&self) -> Result<(), String> {
        if self.eval_table != 1 && self.eval_table != 3 {
            return Err(format!(
                "eval_table = {}: fit-eval makes 1 or 3",
                self.eval_table
            ));
        }
        if self.ks.is_empty() || self.ks.contains(&0) {
            return Err(format!("ks = {:?}: positive numbers wanted", self.ks));
        }
        if self.toolkits.is_empty() {
            return Err("toolkits is empty".into());
        }
        for t in &self.toolkits {
            t.parse::<fit_data::toolkit::ToolkitKind>()
                .map_err(|e| format!("toolkits: {e}"))?;
        }
        if let Some(r) = self
            .references
            .iter()
            .find(|r| !["random", "oracle"].contains(&r.as_str()))
        {
            return Err(format!("references: no reference '{r}' (random or oracle)"));
        }
        if let Some(f) = self.figure.as_deref().filter(|f| *f != "fig3a") {
            return Err(format!(
                "figure = '{f}': the figure drawn from runs is fig3a"
            ));
        }
        if self.variants.is_empty() {
            return Err("no [[variant]]".into());
        }
        let mut names = std::collections::HashSet::new();
        for v in &self.variants {
            let plain = !v.name.is_empty()
                && v.name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c));
            if !plain || v.name.starts_with('.') {
                return Err(format!(
                    "variant name '{}': letters, digits, '-', '_' and '.' only (it is a folder)",
                    v.name
                ));
            }
            if !names.insert(&v.name) {
                return Err(format!("variant '{}' twice", v.name));
            }
        }
        Ok(())
    }
}

/// The tables in `dir` (file stems of `*.toml`), sorted.
pub fn names(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .filter_map(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .collect();
    names.sort();
    names
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<TableSpec, TableError> {
        TableSpec::parse(text, Path::new("t.toml"))
    }

    const HEAD: &str = "title = \"t\"\neval_table = 1\nks = [1]\ntoolkits = [\"original\"]\n";

    #[test]
    fn a_table_reads_its_variants_in_order() {
        let spec = parse(&format!(
            "{HEAD}references = [\"random\"]\n[[variant]]\nname = \"a\"\n\
             [[variant]]\nname = \"b\"\nset = [\"loss.shape=0\"]\n"
        ))
        .unwrap();
        assert_eq!(spec.variants.len(), 2);
        assert_eq!(spec.variants[0].set, Vec::<String>::new());
        assert_eq!(spec.variants[1].set, ["loss.shape=0"]);
        assert_eq!(spec.references, ["random"]);
    }

    #[test]
    fn bad_tables_name_the_file_and_the_problem() {
        for (text, needle) in [
            (
                format!("{HEAD}[[variant]]\nname = \"a\"\nsets = []\n"),
                "unknown field",
            ),
            (
                format!("{HEAD}[[variant]]\nname = \"a\"\n[[variant]]\nname = \"a\"\n"),
                "twice",
            ),
            (format!("{HEAD}[[variant]]\nname = \"../a\"\n"), "folder"),
            (
                HEAD.replace("[1]", "[0]") + "[[variant]]\nname = \"a\"\n",
                "positive",
            ),
            (
                HEAD.replace("original", "box2") + "[[variant]]\nname = \"a\"\n",
                "toolkits",
            ),
            (
                format!("{HEAD}references = [\"best\"]\n[[variant]]\nname = \"a\"\n"),
                "'best'",
            ),
            (HEAD.to_string(), "variant"),
        ] {
            let err = parse(&text).unwrap_err().to_string();
            assert!(
                err.starts_with("t.toml: ") && err.contains(needle),
                "{needle}: {err}"
            );
            assert_eq!(err.lines().count(), 1, "{err}");
        }
    }

    #[test]
    fn an_unknown_table_lists_the_known_ones() {
        let dir = tempfile::tempdir().unwrap();
        for n in ["1", "3a"] {
            std::fs::write(dir.path().join(format!("{n}.toml")), "").unwrap();
        }
        let err = TableSpec::load(dir.path(), "9").unwrap_err().to_string();
        assert!(
            err.contains("no table '9'") && err.contains("1, 3a"),
            "{err}"
        );
        let elsewhere = dir.path().join("configs/tables");
        let err = TableSpec::load(&elsewhere, "1").unwrap_err().to_string();
        assert!(err.contains("configs/tables: no such folder"), "{err}");
    }
}
