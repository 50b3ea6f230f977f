//! One training at a time in a run folder: `fit-train` holds an exclusive lock on
//! `RUN/run.lock` for as long as it runs, so a second `fit-train` on the same folder
//! (`--resume` and `--force` included, or a table-runner job) stops at once with an error
//! naming the folder and the holder instead of writing the same checkpoints beside it. The
//! lock is the operating system's (`File::try_lock`): it goes with the process, so a lock left
//! by a killed process never blocks `--resume`.

use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// The held lock of a run folder; released when dropped (or when the process ends).
#[derive(Debug)]
pub struct RunLock {
    _file: std::fs::File,
    path: PathBuf,
}

impl RunLock {
    /// The lock file of a run folder.
    pub fn path(run: &Path) -> PathBuf {
        run.join("run.lock")
    }

    /// Takes the run folder's lock (making the folder if needed), writing this process' id
    /// and start time into it; an error naming the folder and the holder when another process
    /// holds it.
    pub fn acquire(run: &Path) -> Result<RunLock> {
        let ctx = |e: std::io::Error| Error::checkpoint(run, e);
        std::fs::create_dir_all(run).map_err(ctx)?;
        let path = Self::path(run);
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(|e| Error::checkpoint(&path, e))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                let holder = holder.split_whitespace().collect::<Vec<_>>().join(" ");
                return Err(Error::checkpoint(
                    run,
                    format!(
                        "in use by another training ({}); wait for it to end or stop it, or \
                     set another train.out",
                        if holder.is_empty() {
                            "holder unknown".to_string()
                        } else {
                            holder
                        }
                    ),
                ));
            }
            Err(std::fs::TryLockError::Error(e)) => {
                return Err(Error::checkpoint(&path, e));
            }
        }
        let started = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        let text = format!(
            "pid {} started at unix time {started}\n",
            std::process::id()
        );
        let write = |f: &mut std::fs::File| -> std::io::Result<()> {
            f.set_len(0)?;
            f.rewind()?;
            f.write_all(text.as_bytes())?;
            f.flush()
        };
        write(&mut file).map_err(|e| Error::checkpoint(&path, e))?;
        Ok(RunLock { _file: file, path })
    }

    /// The lock file held.
    pub fn file(&self) -> &Path {
        &self.path
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_held_run_folder_refuses_a_second_holder_until_released() {
        let tmp = tempfile::tempdir().unwrap();
        let run = tmp.path().join("run");
        let first = RunLock::acquire(&run).unwrap();
        let err = RunLock::acquire(&run).unwrap_err().to_string();
        assert!(err.contains(&run.display().to_string()), "{err}");
        assert!(
            err.contains(&format!("pid {}", std::process::id())),
            "{err}"
        );
        drop(first);
        // Released (as when the holder is killed): the next one takes it.
        let again = RunLock::acquire(&run).unwrap();
        assert!(again.file().is_file());
    }
}
