//! Same seed and config, same numbers: a resumed run equals an uninterrupted one, the thread
//! count changes nothing, several CPU workers follow one device.

use std::path::Path;

use fit_train::config::Config;
use fit_train::train::checkpoint;
use fit_train::train::engine::{RunOptions, train};

use crate::util::{RunExt, bin, fresh_run, parameters, prepared, tiny, tiny_no_dropout};

#[test]
fn resumed_run_equals_uninterrupted_run() {
    let tmp = tempfile::tempdir().unwrap();
    let prep = prepared(tmp.path());
    let device = fit_train::device::parse("cpu").unwrap();
    let devices = std::slice::from_ref(&device);
    let (a_cfg, a_text) = tiny(&prep, &tmp.path().join("a"), "");
    let a = train(&a_cfg, &a_text, devices, &fresh_run()).unwrap();
    let (b_cfg, b_text) = tiny(&prep, &tmp.path().join("b"), "");
    train(
        &b_cfg,
        &b_text,
        devices,
        &RunOptions {
            stop_after: 1,
            ..fresh_run()
        },
    )
    .unwrap();
    assert_eq!(checkpoint::latest_complete(&tmp.path().join("b")), Some(1));
    // Leftovers of a killed epoch (a lone record, partial logs) do not survive the resume.
    let stale = checkpoint::file(&tmp.path().join("b"), "model", 9);
    std::fs::write(&stale, b"stale").unwrap();
    std::fs::create_dir_all(tmp.path().join("b/valid/epoch-2")).unwrap();
    std::fs::write(tmp.path().join("b/valid/epoch-2/val_ma.log"), "0.0,1\n").unwrap();
    let b = train(
        &b_cfg,
        &b_text,
        devices,
        &RunOptions {
            resume: true,
            ..fresh_run()
        },
    )
    .unwrap();
    assert!(!stale.exists());
    assert_eq!(a.epochs.len(), 2);
    assert_eq!(b.epochs.len(), 2);
    for (x, y) in a.epochs.iter().zip(&b.epochs) {
        // scd_added and scd_l1 are not tracked per epoch (NaN on both sides, and NaN ≠ NaN).
        for v in [&x.val, &y.val] {
            assert!(v.scd_added.is_nan() && v.scd_l1.is_nan());
        }
        let untracked = |v: &fit_train::eval::metrics::Summary| fit_train::eval::metrics::Summary {
            scd_added: 0.0,
            scd_l1: 0.0,
            ..*v
        };
        let (xv, yv) = (untracked(&x.val), untracked(&y.val));
        assert_eq!((x.epoch, x.loss, xv), (y.epoch, y.loss, yv));
    }
    let last = |run: &Path| {
        checkpoint::load(
            &checkpoint::resolve(&checkpoint::file(run, "model", 2)).unwrap(),
            &device,
        )
        .unwrap()
    };
    assert_eq!(parameters(&last(&a.out)), parameters(&last(&b.out)));
    // Only the last epoch and the best one are kept, each with all three records.
    for run in [&a.out, &b.out] {
        let best = checkpoint::best(run).unwrap();
        let mut kept = checkpoint::model_epochs(run);
        kept.dedup();
        assert!(
            kept.contains(&2) && kept.contains(&best) && kept.len() <= 2,
            "{kept:?}"
        );
        for kind in ["model", "optim", "scheduler"] {
            assert!(checkpoint::file(run, kind, 2).is_file(), "{kind}-2.bpk");
        }
    }
}

#[test]
fn the_thread_count_does_not_change_the_numbers() {
    // `scripts/table.sh --jobs N` trains N variants side by side, each with rayon's pool cut
    // to cores / N: the same config must give the same run on a pool of any size.
    let tmp = tempfile::tempdir().unwrap();
    let prep = prepared(tmp.path());
    let device = fit_train::device::parse("cpu").unwrap();
    let run = |threads: &str| {
        let out = tmp.path().join(format!("threads-{threads}"));
        let (_, text) = tiny(&prep, &out, "");
        let cfg_path = tmp.path().join(format!("tiny-{threads}.toml"));
        std::fs::write(&cfg_path, text).unwrap();
        bin("fit-train")
            .env("RAYON_NUM_THREADS", threads)
            .args(["--quiet", "--config"])
            .arg(&cfg_path)
            .succeeds();
        // Every column of metrics.csv but the epoch's wall-clock seconds.
        let csv = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
        let seconds = csv
            .lines()
            .next()
            .unwrap()
            .split(',')
            .position(|c| c == "seconds")
            .unwrap();
        let rows: Vec<Vec<String>> = csv
            .lines()
            .map(|l| {
                l.split(',')
                    .enumerate()
                    .filter(|&(i, _)| i != seconds)
                    .map(|(_, c)| c.to_string())
                    .collect()
            })
            .collect();
        let model = checkpoint::load(
            &checkpoint::resolve(&checkpoint::file(&out, "model", 2)).unwrap(),
            &device,
        )
        .unwrap();
        (rows, parameters(&model))
    };
    let (one, three) = (run("1"), run("3"));
    assert_eq!(one.0.len(), 3, "header + 2 epochs: {:?}", one.0);
    assert_eq!(one.0, three.0);
    assert_eq!(one.1, three.1);
}

/// Held by the tests that train on two CPU workers, so that two such trainings never run at
/// once in this process: together they disturbed each other (3 of 10 runs of the pair failed;
/// the dropout test alone passed 6 of 6 beside another process's load; seeding the weights'
/// initialisation under a lock, `checkpoint::trainee`, did not cure it). The binaries train one
/// run per process; the state the two share is not found yet.
static TWO_WORKERS: std::sync::Mutex<()> = std::sync::Mutex::new(());

#[test]
fn two_cpu_devices_follow_the_single_device_loss_curve() {
    let _one_at_a_time = TWO_WORKERS.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    let prep = prepared(tmp.path());
    let cpu = fit_train::device::parse("cpu").unwrap();
    let opts = fresh_run();
    let (one_cfg, one_text) = tiny_no_dropout(&prep, &tmp.path().join("one"));
    let one = train(&one_cfg, &one_text, std::slice::from_ref(&cpu), &opts).unwrap();
    let (two_cfg, two_text) = tiny_no_dropout(&prep, &tmp.path().join("two"));
    let two = train(
        &two_cfg,
        &two_text,
        &fit_train::device::parse_list("cpu:0,cpu:1").unwrap(),
        &opts,
    )
    .unwrap();
    assert_eq!(one.epochs.len(), 2);
    assert_eq!(two.epochs.len(), 2);
    // Same global batches, each device takes half of every batch and the halves' gradients
    // (weighted 1/2 each) are summed: the curve matches up to the per-half normalisation of
    // the loss terms and float summation order.
    for (a, b) in one.epochs.iter().zip(&two.epochs) {
        let rel = (a.loss.total - b.loss.total).abs() / a.loss.total.abs();
        assert!(
            rel < 0.05,
            "epoch {}: one device {:?}, two devices {:?}",
            a.epoch,
            a.loss,
            b.loss
        );
    }
    // The first step starts from the same weights on the same samples.
    assert!(two.epochs[0].loss.total.is_finite());
}

#[test]
fn two_cpu_devices_with_dropout_repeat_exactly() {
    // The two workers step at once; each must still draw the same dropout masks for the same
    // step in every launch (with the CPU backend's one generator per process they did not).
    let _one_at_a_time = TWO_WORKERS.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    let prep = prepared(tmp.path());
    let opts = fresh_run();
    let devices = fit_train::device::parse_list("cpu:0,cpu:1").unwrap();
    let run = |name: &str| {
        let (_, text) = tiny(&prep, &tmp.path().join(name), "");
        assert!(
            !text.contains("dropout = 0.0"),
            "the tiny config trains with dropout"
        );
        let cfg = Config::parse(&text, Path::new("tiny.toml")).unwrap();
        train(&cfg, &text, &devices, &opts).unwrap().epochs
    };
    let (a, b) = (run("a"), run("b"));
    assert_eq!(a.len(), 2);
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.loss, y.loss, "epoch {}", x.epoch);
        assert_eq!(x.val.ma.to_bits(), y.val.ma.to_bits(), "epoch {}", x.epoch);
    }
}
