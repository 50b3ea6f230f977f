//! Keeping a run's result files in the repository: `runs/X` (ignored, with the checkpoints) is
//! kept as `results/X` (tracked), so that a table continues from its finished variants on a
//! clean checkout, and `docs/results.in.md` reads them. A result file is a `*.csv`, `*.json` or
//! `*.toml` of the folder itself (not its subfolders), or a figure (`fig*.png`), each at most
//! [`MAX_BYTES`]. The same rule as `scripts/results.py --keep`.

use std::path::{Path, PathBuf};

use super::TableError;

/// The largest file kept: anything bigger is not a result file.
pub const MAX_BYTES: u64 = 1 << 20;

/// Whether a file of a run folder is a result file.
fn is_result(path: &Path) -> bool {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy())
        .unwrap_or_default();
    match path.extension().and_then(|e| e.to_str()) {
        Some("csv" | "json" | "toml") => true,
        Some("png") => name.starts_with("fig"),
        _ => false,
    }
}

/// The result files of `src` (sorted), or an error when there is none or one is too large.
fn result_files(src: &Path) -> Result<Vec<PathBuf>, TableError> {
    let entries = std::fs::read_dir(src).map_err(|e| TableError::io(src, e))?;
    let mut files: Vec<PathBuf> = entries
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_file() && is_result(p))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(TableError::io(
            src,
            "no *.csv, *.json or *.toml result files",
        ));
    }
    for f in &files {
        let size = std::fs::metadata(f)
            .map_err(|e| TableError::io(f, e))?
            .len();
        if size > MAX_BYTES {
            return Err(TableError::io(
                f,
                format!("{size} bytes, larger than a result file should be"),
            ));
        }
    }
    Ok(files)
}

/// Copies the result files of `src` into `dest` (made if missing), each through a temporary
/// name; a file of `dest` with other contents is replaced, and said so on stderr. Returns how
/// many were kept.
pub fn keep(src: &Path, dest: &Path) -> Result<usize, TableError> {
    let files = result_files(src)?;
    std::fs::create_dir_all(dest).map_err(|e| TableError::io(dest, e))?;
    for f in &files {
        let bytes = std::fs::read(f).map_err(|e| TableError::io(f, e))?;
        let target = dest.join(f.file_name().expect("a listed file has a name"));
        if std::fs::read(&target).is_ok_and(|old| old != bytes) {
            eprintln!("replacing {}", target.display());
        }
        fit_data::io::write_atomic(&target, |w| w.write_all(&bytes))
            .map_err(|e| TableError::io(&target, e))?;
    }
    Ok(files.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn result_files_are_kept_and_the_rest_is_not() {
        let tmp = tempfile::tempdir().unwrap();
        let (src, dest) = (tmp.path().join("run"), tmp.path().join("kept"));
        std::fs::create_dir_all(src.join("checkpoint")).unwrap();
        for (name, bytes) in [
            ("metrics.csv", &b"epoch\n1\n"[..]),
            ("config.toml", b"[train]\n"),
            ("variant.json", b"{}"),
            ("fig3a-test.png", b"png"),
            ("curves.png", b"png"),
            ("log.txt", b"x"),
            ("checkpoint/model-1.bpk", b"w"),
        ] {
            std::fs::write(src.join(name), bytes).unwrap();
        }
        assert_eq!(keep(&src, &dest).unwrap(), 4);
        let mut kept: Vec<String> = std::fs::read_dir(&dest)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        kept.sort();
        assert_eq!(
            kept,
            [
                "config.toml",
                "fig3a-test.png",
                "metrics.csv",
                "variant.json"
            ]
        );
        // Kept again with other contents: replaced.
        std::fs::write(src.join("metrics.csv"), "epoch\n1\n2\n").unwrap();
        keep(&src, &dest).unwrap();
        assert_eq!(
            std::fs::read_to_string(dest.join("metrics.csv")).unwrap(),
            "epoch\n1\n2\n"
        );
    }

    #[test]
    fn a_folder_without_results_or_with_a_large_file_is_an_error() {
        let tmp = tempfile::tempdir().unwrap();
        let src = tmp.path().join("run");
        std::fs::create_dir_all(&src).unwrap();
        let err = keep(&src, &tmp.path().join("k")).unwrap_err().to_string();
        assert!(err.contains("no *.csv"), "{err}");
        std::fs::write(src.join("big.json"), vec![b' '; MAX_BYTES as usize + 1]).unwrap();
        let err = keep(&src, &tmp.path().join("k")).unwrap_err().to_string();
        assert!(err.contains("big.json") && err.contains("larger"), "{err}");
        assert!(!tmp.path().join("k").exists());
    }
}
