//! The paper's comparison tables as one command, `fit-eval table N`: every variant of the
//! table (`configs/tables/N.toml`: a name and `--set` overrides of the base config) is trained
//! by `fit-train` and scored by `fit-eval` into `OUT/tableN/VARIANT/`, the references are
//! evaluated beside them, and the table is printed by `fit-eval --compare` (mean ± std over
//! the seeds with `--seeds`).
//!
//! Work is never done twice: a variant evaluated earlier (in `OUT`, or kept in `results/`) is
//! reused, an interrupted one resumed, and one whose training another table of `OUT` has
//! finished (its twin: the same effective config, seed and devices; [`twin`]) is copied or its
//! checkpoint evaluated again. For an `OUT` under `runs/`, each variant's result files are kept
//! in `results/` as it finishes ([`keep`]), so a later call from a clean checkout continues
//! from them. Planning ([`Plan::new`]: raw options → variants with their effective configs and
//! what to do with each) is separate from running ([`Plan::run`]), which starts the binaries
//! beside the running one, `--jobs` variants at a time.

mod keep;
mod spec;
pub mod twin;

pub use keep::keep;
pub use spec::{TableSpec, VariantSpec};

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::time::Instant;

use crate::config::Config;
use crate::error::Error;
use crate::train::checkpoint;

/// What went wrong in a table's run.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    /// A table file that cannot be parsed or used.
    #[error("{}: {problem}", file.display())]
    Spec {
        /// The table's TOML file.
        file: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// No table of that name.
    #[error("no table '{name}' (configs/tables has {known})")]
    UnknownTable {
        /// The name asked for.
        name: String,
        /// The tables there.
        known: String,
    },
    /// A file or folder that cannot be read or written.
    #[error("{}: {problem}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What went wrong.
        problem: String,
    },
    /// A binary the table runs failed (its own messages are above).
    #[error("{command} failed ({status}); its messages are above")]
    Step {
        /// The command line.
        command: String,
        /// How it ended.
        status: String,
    },
    /// Some variants failed.
    #[error("variants failed: {0}")]
    Failed(String),
    /// The base config, a variant's overrides, or an option that cannot be used.
    #[error(transparent)]
    Config(#[from] crate::error::Error),
    /// Writing a result file.
    #[error(transparent)]
    Data(#[from] fit_data::DataError),
}

impl TableError {
    fn io(path: &Path, problem: impl std::fmt::Display) -> TableError {
        TableError::Io {
            path: path.to_path_buf(),
            problem: problem.to_string(),
        }
    }
}

/// The options of `fit-eval table`, as given.
#[derive(Debug, Clone, Default)]
pub struct Options {
    /// The table's name (`1` … `7`, `3a`): `configs/tables/NAME.toml`.
    pub table: String,
    /// The base config.
    pub config: PathBuf,
    /// `train.epochs` for every variant.
    pub epochs: Option<usize>,
    /// Train every variant with `train.seed = 0 … N−1`.
    pub seeds: Option<usize>,
    /// The k values evaluated instead of the table's.
    pub ks: Option<Vec<usize>>,
    /// Where the runs and the table go.
    pub out: PathBuf,
    /// Train and evaluate only these variants (names without `-seedS`, or with).
    pub only: Vec<String>,
    /// Extra `--set` overrides for every variant.
    pub sets: Vec<String>,
    /// `fit-train --devices` for every variant.
    pub devices: Option<String>,
    /// Variants trained and evaluated at a time.
    pub jobs: usize,
    /// Train and evaluate again what has finished.
    pub force: bool,
    /// The command line, as `meta.json` records it.
    pub command: String,
    /// The repository (where `configs/tables/` and `results/` are): the working folder.
    pub root: PathBuf,
}

/// What is done with a variant.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// Its evaluation is there (in `OUT` or kept in `results/`): reused from this folder.
    Reuse(PathBuf),
    /// Left out by `--only` and not finished earlier: not in the table.
    Missing,
    /// Trained (resumed when it has checkpoints) and evaluated.
    Train {
        /// `--resume`: its checkpoints are there.
        resume: bool,
    },
    /// The same training finished in this folder and was evaluated at the table's k and
    /// toolkits: its result files are copied.
    CopyTwin(PathBuf),
    /// The same training finished in this folder: its checkpoint is evaluated.
    EvaluateTwin(PathBuf),
}

/// One run of the table: a variant (and seed).
#[derive(Debug, Clone)]
pub struct Entry {
    /// `VARIANT` or `VARIANT-seedS`.
    pub name: String,
    /// Its folder, `OUT/tableN/NAME`.
    pub run: PathBuf,
    /// fit-train's `--set` overrides, in order (`train.out` first).
    pub sets: Vec<String>,
    /// The effective config those give.
    pub config: Config,
    /// What is done with it.
    pub action: Action,
}

/// A validated table run (stage one of `fit-eval table`).
#[derive(Debug, Clone)]
pub struct Plan {
    /// The table's spec.
    pub spec: TableSpec,
    /// The options.
    pub options: Options,
    /// The k values evaluated.
    pub ks: Vec<usize>,
    /// `OUT/tableN`.
    pub dir: PathBuf,
    /// `results/X/tableN` for `OUT = runs/X`: where result files are kept.
    pub kept: Option<PathBuf>,
    /// The runs, in the table's order.
    pub entries: Vec<Entry>,
}

/// `results/X` for a folder `runs/X` (relative to the repository), else nothing.
pub fn kept_dir(dir: &Path) -> Option<PathBuf> {
    dir.strip_prefix("runs")
        .ok()
        .filter(|rest| !rest.as_os_str().is_empty())
        .map(|rest| Path::new("results").join(rest))
}

/// The runs of a table as `(name, overrides)`: one per variant, or one per variant and seed
/// (`NAME-seedS`, with `train.seed=S` last) with `seeds`.
pub fn expand(spec: &TableSpec, seeds: Option<usize>) -> Vec<(String, Vec<String>)> {
    let mut out = Vec::new();
    for v in &spec.variants {
        match seeds {
            None => out.push((v.name.clone(), v.set.clone())),
            Some(n) => {
                for s in 0..n {
                    let mut set = v.set.clone();
                    set.push(format!("train.seed={s}"));
                    out.push((format!("{}-seed{s}", v.name), set));
                }
            }
        }
    }
    out
}

/// Whether `--only` wants a run: its name or its variant's (the name without `-seedS`).
fn wanted(only: &[String], name: &str) -> bool {
    let variant = match name.rsplit_once("-seed") {
        Some((v, s)) if !s.is_empty() && s.chars().all(|c| c.is_ascii_digit()) => v,
        _ => name,
    };
    only.is_empty() || only.iter().any(|o| o == name || o == variant)
}

/// The evaluation file of a run folder for fit-eval's table `t`.
fn evaluation(run: &Path, t: u32) -> PathBuf {
    run.join("eval").join(format!("table{t}-test.json"))
}

impl Plan {
    /// Raw options → the variants, their effective configs and what to do with each, from
    /// what is on disk now.
    pub fn new(options: Options) -> Result<Plan, TableError> {
        let spec = TableSpec::load(&spec::dir(&options.root), &options.table)?;
        if options.jobs == 0 {
            return Err(TableError::from(Error::usage(
                "--jobs 0",
                "a positive number of variants at a time",
            )));
        }
        if options.seeds == Some(0) {
            return Err(TableError::from(Error::usage(
                "--seeds 0",
                "at least one seed",
            )));
        }
        let ks = options.ks.clone().unwrap_or_else(|| spec.ks.clone());
        if let Some(bad) = ks.iter().find(|&&k| k == 0) {
            return Err(TableError::from(Error::usage(
                format!("--k {bad}"),
                "k is the number of missing parts, at least 1",
            )));
        }
        let base = std::fs::read_to_string(&options.config)
            .map_err(|e| TableError::io(&options.config, e))?;
        let dir = options.out.join(format!("table{}", options.table));
        let kept = kept_dir(&dir);
        let runs = expand(&spec, options.seeds);
        for o in &options.only {
            if !runs.iter().any(|(n, _)| wanted(std::slice::from_ref(o), n)) {
                return Err(TableError::from(Error::usage(
                    format!("--only {o}"),
                    format!("table {} has no such variant", options.table),
                )));
            }
        }
        let mut entries = Vec::new();
        for (name, variant_sets) in runs {
            let run = dir.join(&name);
            let mut sets = vec![format!("train.out={:?}", run.display().to_string())];
            if let Some(e) = options.epochs {
                sets.push(format!("train.epochs={e}"));
            }
            sets.extend(variant_sets);
            sets.extend(options.sets.iter().cloned());
            let (config, _) = Config::parse_with_overrides(&base, &options.config, &sets)?;
            entries.push(Entry {
                name,
                run,
                sets,
                config,
                action: Action::Missing,
            });
        }
        let mut plan = Plan {
            spec,
            options,
            ks,
            dir,
            kept,
            entries,
        };
        let candidates = plan.candidates();
        for i in 0..plan.entries.len() {
            plan.entries[i].action = plan.action(&plan.entries[i], &candidates);
        }
        Ok(plan)
    }

    /// The finished runs of `OUT` (every table's) and of its kept `results/` folder.
    fn candidates(&self) -> Vec<PathBuf> {
        let mut tables: Vec<PathBuf> = vec![self.options.out.clone()];
        if let Some(k) = kept_dir(&self.options.out) {
            tables.push(k);
        }
        let mut out = Vec::new();
        for base in tables {
            let mut dirs: Vec<PathBuf> = std::fs::read_dir(&base)
                .into_iter()
                .flatten()
                .flatten()
                .map(|e| e.path())
                .filter(|p| {
                    p.is_dir()
                        && p.file_name()
                            .is_some_and(|n| n.to_string_lossy().starts_with("table"))
                })
                .flat_map(|t| {
                    std::fs::read_dir(t)
                        .into_iter()
                        .flatten()
                        .flatten()
                        .map(|e| e.path())
                        .filter(|p| p.is_dir())
                })
                .collect();
            dirs.sort();
            out.extend(dirs);
        }
        out
    }

    fn devices(&self) -> String {
        self.options.devices.clone().unwrap_or_else(|| "cpu".into())
    }

    /// What to do with `entry`, from what is on disk (`candidates`: the finished runs a twin
    /// is looked for among).
    fn action(&self, entry: &Entry, candidates: &[PathBuf]) -> Action {
        let t = self.spec.eval_table;
        let wanted = wanted(&self.options.only, &entry.name);
        if !self.options.force || !wanted {
            if evaluation(&entry.run, t).is_file() {
                return Action::Reuse(entry.run.clone());
            }
            if let Some(kept) = &self.kept {
                let k = kept.join(&entry.name);
                if evaluation(&k, t).is_file() {
                    return Action::Reuse(k);
                }
            }
        }
        if !wanted {
            return Action::Missing;
        }
        if self.options.force {
            return Action::Train { resume: false };
        }
        if !checkpoint::model_epochs(&entry.run).is_empty() {
            return Action::Train { resume: true };
        }
        let find = |what| {
            twin::find(
                &entry.config,
                &self.devices(),
                &self.ks,
                &self.spec.toolkits,
                what,
                &entry.run,
                candidates,
            )
        };
        if t == 1
            && let Some(twin) = find(twin::Want::Evaluation)
        {
            return Action::CopyTwin(twin);
        }
        match find(twin::Want::Checkpoint) {
            Some(twin) => Action::EvaluateTwin(twin),
            None => Action::Train { resume: false },
        }
    }

    /// One line per run: its name and what is done with it.
    pub fn describe(&self) -> Vec<String> {
        self.entries
            .iter()
            .map(|e| match &e.action {
                Action::Reuse(from) if *from == e.run => {
                    format!("{}: finished earlier, reused", e.name)
                }
                Action::Reuse(from) => format!(
                    "{}: finished in an earlier call, its evaluation reused from {}",
                    e.name,
                    from.display()
                ),
                Action::Missing => format!("{}: left out (--only), not in the table", e.name),
                Action::Train { resume: true } => format!("{}: resumed", e.name),
                Action::Train { resume: false } => format!(
                    "{}: fit-train {}",
                    e.name,
                    if e.sets.len() > 1 {
                        e.sets[1..].join(" ")
                    } else {
                        "(config as is)".into()
                    }
                ),
                Action::CopyTwin(t) => format!(
                    "{}: the same training as {} (config, seed, devices): its results copied",
                    e.name,
                    t.display()
                ),
                Action::EvaluateTwin(t) => format!(
                    "{}: the same training as {} (config, seed, devices): its checkpoint evaluated",
                    e.name,
                    t.display()
                ),
            })
            .collect()
    }

    /// Runs the plan: makes the built-in data the config names when missing, trains and
    /// evaluates what it must (`jobs` at a time), evaluates the references, prints the table,
    /// writes `meta.json` and keeps the result files.
    pub fn run(&self) -> Result<(), TableError> {
        let start = Instant::now();
        let bin = Binaries::beside_this_one()?;
        // The data is read only by trainings, evaluations and the references.
        let evaluates = self
            .entries
            .iter()
            .any(|e| matches!(e.action, Action::Train { .. } | Action::EvaluateTwin(_)));
        if evaluates || !self.spec.references.is_empty() {
            self.make_data(&bin)?;
        }
        for line in self.describe() {
            eprintln!("== {line}");
        }
        std::fs::create_dir_all(&self.dir).map_err(|e| TableError::io(&self.dir, e))?;
        let commit = commit();
        let work: Vec<&Entry> = self
            .entries
            .iter()
            .filter(|e| {
                matches!(
                    e.action,
                    Action::Train { .. } | Action::EvaluateTwin(_) | Action::CopyTwin(_)
                )
            })
            .collect();
        let queue = Mutex::new(work.into_iter());
        let failed = Mutex::new(Vec::new());
        let threads = if self.options.jobs > 1 && std::env::var_os("RAYON_NUM_THREADS").is_none() {
            let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
            Some((cores / self.options.jobs).max(1))
        } else {
            None
        };
        std::thread::scope(|s| {
            for _ in 0..self.options.jobs {
                s.spawn(|| {
                    loop {
                        let next = queue.lock().unwrap_or_else(|e| e.into_inner()).next();
                        let Some(entry) = next else { break };
                        if let Err(e) = self.run_entry(&bin, entry, &commit, threads) {
                            eprintln!("{}: {e}", entry.name);
                            failed
                                .lock()
                                .unwrap_or_else(|e| e.into_inner())
                                .push(entry.name.clone());
                        }
                    }
                });
            }
        });
        let failed = failed.into_inner().unwrap_or_else(|e| e.into_inner());
        if !failed.is_empty() {
            return Err(TableError::Failed(failed.join(", ")));
        }
        let mut runs: Vec<PathBuf> = self
            .entries
            .iter()
            .filter_map(|e| match &e.action {
                Action::Missing => None,
                Action::Reuse(from) => Some(from.clone()),
                _ => Some(e.run.clone()),
            })
            .collect();
        let base = self.options.config.as_os_str();
        for r in &self.spec.references {
            let seeds: Vec<Option<usize>> = match (r.as_str(), self.options.seeds) {
                ("random", Some(n)) => (0..n).map(Some).collect(),
                _ => vec![None],
            };
            for seed in seeds {
                let name = seed.map_or(r.clone(), |s| format!("{r}-seed{s}"));
                let out = self.dir.join(&name);
                let mut c = bin.command("fit-eval");
                c.arg("--quiet")
                    .arg("--config")
                    .arg(base)
                    .args(["--baseline", r]);
                if let Some(s) = seed {
                    c.args(["--random-seed", &s.to_string()]);
                }
                c.args(self.scoring())
                    .arg("--out")
                    .arg(&out)
                    .stdout(Stdio::null());
                run(&mut c)?;
                runs.push(out.join("table1-test.json"));
            }
        }
        let t = self.spec.eval_table.to_string();
        let compare = || {
            let mut c = bin.command("fit-eval");
            c.arg("--compare")
                .args(&runs)
                .arg("--out")
                .arg(&self.dir)
                .args(["--table", &t]);
            c
        };
        let mut c = compare();
        if self.spec.figure.is_some() {
            c.arg("--fig3a").arg(self.dir.join("fig3a-test.png"));
        }
        run(&mut c)?;
        if self.options.seeds.is_some() {
            run(compare().arg("--over-seeds"))?;
        }
        self.write_meta(&runs, &commit, start.elapsed().as_secs())?;
        if let Some(kept) = &self.kept {
            keep(&self.dir, kept)?;
        }
        eprintln!(
            "table {}: {} s; runs in {}",
            self.options.table,
            start.elapsed().as_secs(),
            self.dir.display()
        );
        Ok(())
    }

    /// The built-in procedural data a shipped config names (`configs/synth-CATEGORY.toml`,
    /// `configs/quickstart.toml`), made as `scripts/builtin-data.sh` makes it when its test
    /// split is not prepared; any other config's `data.prep` must be prepared already.
    fn make_data(&self, bin: &Binaries) -> Result<(), TableError> {
        let cfg = Config::load(&self.options.config)?;
        let prep = &cfg.data.prep;
        let name = self
            .options
            .config
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let shapes = |var: &str, default: usize| -> Result<usize, TableError> {
            match std::env::var(var) {
                Ok(v) => v.parse().map_err(|_| {
                    TableError::from(Error::usage(format!("{var}={v}"), "a number of shapes"))
                }),
                Err(_) => Ok(default),
            }
        };
        let (category, count) = if let Some(c) = name
            .strip_prefix("synth-")
            .and_then(|n| n.strip_suffix(".toml"))
        {
            (
                c.to_string(),
                shapes("PRESET_SHAPES", if c == "chair" { 5000 } else { 2000 })?,
            )
        } else if prep.join("test/manifest.json").is_file() {
            return Ok(());
        } else if name == "quickstart.toml" {
            ("chair".to_string(), shapes("QUICKSTART_SHAPES", 1200)?)
        } else {
            return Err(TableError::io(
                prep,
                format!(
                    "not prepared (data.prep of {})",
                    self.options.config.display()
                ),
            ));
        };
        let work = prep.parent().unwrap_or(Path::new("."));
        let partnet = work.join("partnet");
        if partnet.is_dir() {
            let have = std::fs::read_dir(&partnet)
                .map_err(|e| TableError::io(&partnet, e))?
                .flatten()
                .filter(|e| e.path().is_dir() && e.file_name() != "train_val_test_split")
                .count();
            if have != count {
                return Err(TableError::io(
                    &partnet,
                    format!(
                        "holds {have} shapes, not the {count} this needs: move it away (the \
                         prepared {} with it) or set PRESET_SHAPES={have}",
                        prep.display()
                    ),
                ));
            }
        } else {
            let mut c = bin.command("fit-data");
            c.args([
                "synth",
                "--category",
                &category,
                "--count",
                &count.to_string(),
                "--seed",
                "0",
                "--out",
            ])
            .arg(&partnet);
            run(&mut c)?;
        }
        let mut c = bin.command("fit-data");
        c.args(["prepare", "--partnet"])
            .arg(&partnet)
            .args(["--category", &category, "--out"])
            .arg(prep)
            .args(["--points", "256"]);
        run(&mut c)
    }

    /// fit-eval's scoring arguments: the table, the k values and the toolkits.
    fn scoring(&self) -> Vec<String> {
        let join = |v: Vec<String>| v.join(",");
        vec![
            "--table".into(),
            self.spec.eval_table.to_string(),
            "--k".into(),
            join(self.ks.iter().map(|k| k.to_string()).collect()),
            "--toolkit".into(),
            join(self.spec.toolkits.clone()),
        ]
    }

    /// Trains (or copies) and evaluates one run, writes its `variant.json` and keeps its files.
    fn run_entry(
        &self,
        bin: &Binaries,
        e: &Entry,
        commit: &str,
        threads: Option<usize>,
    ) -> Result<(), TableError> {
        let devices = self.devices();
        let trained = match &e.action {
            Action::CopyTwin(twin) => return self.copy_twin(e, twin),
            Action::EvaluateTwin(twin) => {
                keep(twin, &e.run)?;
                twin.clone()
            }
            Action::Train { resume } => {
                if self.options.force && e.run.exists() {
                    std::fs::remove_dir_all(&e.run).map_err(|err| TableError::io(&e.run, err))?;
                }
                let mut c = bin.command("fit-train");
                c.arg("--quiet").arg("--config").arg(&self.options.config);
                for s in &e.sets {
                    c.args(["--set", s]);
                }
                if let Some(d) = &self.options.devices {
                    c.args(["--devices", d]);
                }
                if *resume {
                    c.arg("--resume");
                }
                if let Some(n) = threads {
                    c.env("RAYON_NUM_THREADS", n.to_string());
                }
                // Its summary line goes with the progress messages: stdout is the table's.
                run(c.stdout(std::io::stderr()))?;
                e.run.clone()
            }
            Action::Reuse(_) | Action::Missing => return Ok(()),
        };
        let t0 = Instant::now();
        let mut c = bin.command("fit-eval");
        c.arg("--quiet")
            .arg("--config")
            .arg(&self.options.config)
            .arg("--checkpoint")
            .arg(&trained)
            .arg("--out")
            .arg(e.run.join("eval"))
            .args(self.scoring())
            .stdout(Stdio::null());
        if let Some(n) = threads {
            c.env("RAYON_NUM_THREADS", n.to_string());
        }
        run(&mut c)?;
        let eval_seconds = t0.elapsed().as_secs();
        // The training's time is its epochs' own (metrics.csv), so that a run resumed over
        // several calls counts every epoch once and a wait between them not at all.
        let train_seconds = training_seconds(&trained.join("metrics.csv"));
        eprintln!(
            "== {}: {train_seconds} s of training, {eval_seconds} s of evaluation",
            e.name
        );
        let mut meta = serde_json::json!({
            "variant": e.name,
            "seconds": train_seconds + eval_seconds,
            "train_seconds": train_seconds,
            "eval_seconds": eval_seconds,
            "jobs": self.options.jobs,
            "devices": devices,
            "commit": commit,
            "finished": utc_now(),
        });
        if trained != e.run {
            meta["twin_of"] = trained.display().to_string().into();
        }
        fit_data::io::write_json(&e.run.join("variant.json"), &meta)?;
        self.keep_entry(e)
    }

    /// A twin evaluated at the table's settings: its result files and evaluation copied into
    /// the run, its `variant.json` naming it (its seconds and commit stay the twin's).
    fn copy_twin(&self, e: &Entry, twin: &Path) -> Result<(), TableError> {
        keep(twin, &e.run)?;
        keep(&twin.join("eval"), &e.run.join("eval"))?;
        let mut meta: serde_json::Value = fit_data::io::read_json(&twin.join("variant.json"))
            .unwrap_or_else(|_| serde_json::json!({}));
        meta["variant"] = e.name.clone().into();
        meta["twin_of"] = twin.display().to_string().into();
        if meta.get("devices").is_none() {
            meta["devices"] = self.devices().into();
        }
        fit_data::io::write_json(&e.run.join("variant.json"), &meta)?;
        self.keep_entry(e)
    }

    /// A finished run's result files kept at once in `results/` (for `OUT` under `runs/`), so
    /// that a table whose call ends half-way continues from them even when `runs/` is gone.
    fn keep_entry(&self, e: &Entry) -> Result<(), TableError> {
        if let Some(kept) = &self.kept {
            keep(&e.run, &kept.join(&e.name))?;
            keep(&e.run.join("eval"), &kept.join(&e.name).join("eval"))?;
        }
        Ok(())
    }

    /// `meta.json`: the command, the code it ran, the seconds of this call (runs reused from an
    /// earlier call count 0 here) and of every run as it ran (each one's `variant.json`).
    fn write_meta(&self, runs: &[PathBuf], commit: &str, seconds: u64) -> Result<(), TableError> {
        let mut variant_seconds = 0;
        let mut commits: Vec<String> = Vec::new();
        for r in runs {
            let Ok(v) = fit_data::io::read_json::<serde_json::Value>(&r.join("variant.json"))
            else {
                continue;
            };
            variant_seconds += v["seconds"].as_u64().unwrap_or(0);
            if let Some(c) = v["commit"]
                .as_str()
                .filter(|c| !commits.iter().any(|k| k == c))
            {
                commits.push(c.to_string());
            }
        }
        let missing: Vec<&str> = self
            .entries
            .iter()
            .filter(|e| e.action == Action::Missing)
            .map(|e| e.name.as_str())
            .collect();
        let meta = serde_json::json!({
            "table": self.options.table,
            "command": self.options.command,
            "commit": commit,
            "config": self.options.config.display().to_string(),
            "seeds": self.options.seeds.unwrap_or(1),
            "only": self.options.only.join(","),
            "missing": missing.join(","),
            "jobs": self.options.jobs,
            "seconds": seconds,
            "variant_seconds": variant_seconds,
            "variant_commits": commits.join(","),
            "finished": utc_now(),
        });
        fit_data::io::write_json(&self.dir.join("meta.json"), &meta)?;
        Ok(())
    }
}

/// The sum of a `metrics.csv`'s `seconds` column, rounded (0 when it cannot be read).
pub fn training_seconds(csv: &Path) -> u64 {
    let Ok(text) = std::fs::read_to_string(csv) else {
        return 0;
    };
    let mut lines = text.lines();
    let Some(col) = lines
        .next()
        .and_then(|h| h.split(',').position(|c| c == "seconds"))
    else {
        return 0;
    };
    let total: f64 = lines
        .filter_map(|l| l.split(',').nth(col)?.parse::<f64>().ok())
        .sum();
    total.round() as u64
}

/// The workspace's binaries beside the running one (`target/release/` for a release build).
struct Binaries(PathBuf);

impl Binaries {
    /// The folder of the running binary (fit-train and fit-data are looked for there when
    /// they are run).
    fn beside_this_one() -> Result<Binaries, TableError> {
        let exe = std::env::current_exe().map_err(|e| TableError::io(Path::new("fit-eval"), e))?;
        Ok(Binaries(
            exe.parent().map(Path::to_path_buf).unwrap_or_default(),
        ))
    }

    fn command(&self, name: &str) -> Command {
        Command::new(self.0.join(name))
    }
}

/// Runs a command to its end; an error names it unless it succeeded (or names the binary
/// when it is not built).
fn run(c: &mut Command) -> Result<(), TableError> {
    let program = Path::new(c.get_program());
    if !program.is_file() {
        return Err(TableError::io(
            program,
            "not built (cargo build --release -p fit-data -p fit-train)",
        ));
    }
    let shown = std::iter::once(c.get_program())
        .chain(c.get_args())
        .map(|a| a.to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join(" ");
    match c.status() {
        Ok(status) if status.success() => Ok(()),
        Ok(status) => Err(TableError::Step {
            command: shown,
            status: status.to_string(),
        }),
        Err(e) => Err(TableError::Step {
            command: shown,
            status: e.to_string(),
        }),
    }
}

/// The code's commit (`git rev-parse --short HEAD`), marked when crates/, configs/ or
/// scripts/ have uncommitted changes; `unknown` outside a git checkout.
fn commit() -> String {
    let out = Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .output();
    let Some(hash) = out
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    else {
        return "unknown".into();
    };
    let clean = Command::new("git")
        .args([
            "diff", "--quiet", "HEAD", "--", "crates", "configs", "scripts",
        ])
        .status()
        .is_ok_and(|s| s.success());
    if clean {
        hash
    } else {
        format!("{hash} (uncommitted changes)")
    }
}

/// Now in UTC, `YYYY-MM-DDTHH:MM:SSZ`.
fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs() as i64);
    let (day, t) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    format!(
        "{}T{:02}:{:02}:{:02}Z",
        crate::bundle::civil_date(day),
        t / 3600,
        t / 60 % 60,
        t % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn root() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
    }

    fn options(table: &str, out: &Path) -> Options {
        Options {
            table: table.into(),
            config: root().join("configs/tiny.toml"),
            out: out.to_path_buf(),
            jobs: 1,
            root: root(),
            ..Options::default()
        }
    }

    #[test]
    fn every_shipped_table_plans_on_the_tiny_config() {
        let tmp = tempfile::tempdir().unwrap();
        for name in spec::names(&spec::dir(&root())) {
            let plan =
                Plan::new(options(&name, tmp.path())).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(!plan.entries.is_empty());
            for e in &plan.entries {
                assert_eq!(e.config.train.out, plan.dir.join(&e.name), "{name}");
                assert_eq!(
                    e.action,
                    Action::Train { resume: false },
                    "{name} {}",
                    e.name
                );
            }
        }
    }

    #[test]
    fn seeds_expand_every_variant_and_only_picks_by_variant_or_run() {
        let tmp = tempfile::tempdir().unwrap();
        let plan = Plan::new(Options {
            seeds: Some(2),
            only: vec!["no-L_t".into(), "no-L_r-seed1".into()],
            ..options("5", tmp.path())
        })
        .unwrap();
        let names: Vec<&str> = plan.entries.iter().map(|e| e.name.as_str()).collect();
        assert_eq!(
            names[..4],
            [
                "all-terms-seed0",
                "all-terms-seed1",
                "no-L_t-seed0",
                "no-L_t-seed1"
            ]
        );
        let trained: Vec<&str> = plan
            .entries
            .iter()
            .filter(|e| e.action != Action::Missing)
            .map(|e| e.name.as_str())
            .collect();
        assert_eq!(trained, ["no-L_t-seed0", "no-L_t-seed1", "no-L_r-seed1"]);
        let seeded = &plan.entries[3];
        assert_eq!(seeded.config.train.seed, 1);
        assert_eq!(seeded.config.loss.translation, 0.0);
        let err = Plan::new(Options {
            only: vec!["no-L_x".into()],
            ..options("5", tmp.path())
        })
        .unwrap_err()
        .to_string();
        assert!(err.contains("--only no-L_x"), "{err}");
    }

    /// A finished variant is reused, an interrupted one resumed, and a variant of another table
    /// with the same training is copied (evaluated at this table's settings) or evaluated.
    #[test]
    fn finished_interrupted_and_twin_runs_are_not_trained_again() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path();
        // Table 4's concat-none evaluated; concat-encoder interrupted (a checkpoint, no
        // evaluation).
        let t4 = Plan::new(options("4", out)).unwrap();
        let none = &t4.entries[0];
        std::fs::create_dir_all(none.run.join("eval")).unwrap();
        std::fs::write(evaluation(&none.run, 1), "[]").unwrap();
        let encoder = &t4.entries[1];
        std::fs::create_dir_all(crate::train::checkpoint::dir(&encoder.run)).unwrap();
        std::fs::write(crate::train::checkpoint::file(&encoder.run, "model", 1), "").unwrap();
        // Table 2's fit finished with its config written and evaluated at k = 1, original.
        let t2 = Plan::new(options("2", out)).unwrap();
        let fit = &t2.entries[0];
        std::fs::create_dir_all(fit.run.join("eval")).unwrap();
        std::fs::write(fit.run.join("config.toml"), fit.config.to_toml().unwrap()).unwrap();
        std::fs::write(fit.run.join("variant.json"), "{}").unwrap();
        let row = crate::eval::tables::Row {
            k: 1,
            group: "original".into(),
            proportion: 1.0,
            summary: Default::default(),
            ci95: Default::default(),
        };
        fit_data::io::write_json(&evaluation(&fit.run, 1), &vec![row]).unwrap();
        let t4 = Plan::new(options("4", out)).unwrap();
        let actions: Vec<&Action> = t4.entries.iter().map(|e| &e.action).collect();
        assert_eq!(actions[0], &Action::Reuse(t4.entries[0].run.clone()));
        assert_eq!(actions[1], &Action::Train { resume: true });
        assert_eq!(actions[2], &Action::Train { resume: false });
        // concat-both is the tiny config's own pose_concat: Table 2's fit.
        assert_eq!(actions[3], &Action::CopyTwin(fit.run.clone()));
        // Table 3 scores Table 1's training at k = 2 by pair kind: it wants the checkpoint.
        let t3 = Plan::new(options("3", out)).unwrap();
        assert_eq!(t3.entries[0].action, Action::Train { resume: false });
        std::fs::create_dir_all(crate::train::checkpoint::dir(&fit.run)).unwrap();
        std::fs::write(crate::train::checkpoint::file(&fit.run, "model", 2), "").unwrap();
        let t3 = Plan::new(options("3", out)).unwrap();
        assert_eq!(t3.entries[0].action, Action::EvaluateTwin(fit.run.clone()));
        // --force trains again what has finished, but not what --only leaves out.
        let forced = Plan::new(Options {
            force: true,
            only: vec!["concat-encoder".into()],
            ..options("4", out)
        })
        .unwrap();
        assert_eq!(
            forced.entries[0].action,
            Action::Reuse(forced.entries[0].run.clone())
        );
        assert_eq!(forced.entries[1].action, Action::Train { resume: false });
        assert_eq!(forced.entries[2].action, Action::Missing);
    }

    #[test]
    fn results_are_kept_for_runs_under_runs_only() {
        assert_eq!(
            kept_dir(Path::new("runs/tables/table4")),
            Some(PathBuf::from("results/tables/table4"))
        );
        assert_eq!(kept_dir(Path::new("/tmp/x/table4")), None);
        assert_eq!(kept_dir(Path::new("runs")), None);
    }

    #[test]
    fn training_seconds_add_the_epochs_own() {
        let tmp = tempfile::tempdir().unwrap();
        let csv = tmp.path().join("metrics.csv");
        std::fs::write(&csv, "epoch,loss,seconds\n1,0.5,10.25\n2,0.4,11.5\n").unwrap();
        assert_eq!(training_seconds(&csv), 22);
        assert_eq!(training_seconds(&tmp.path().join("none.csv")), 0);
    }
}
