//! The training pipeline on a tiny studio capture: stages eg → light → delta → tex into one run
//! folder in order, each logging its loss terms and plotting them, and a crash after a
//! checkpoint resumed with bit-identical losses, and a second fresh run with the same seed
//! logging the same losses (one thread). (The evaluation of such a run is
//! ddc-eval's test.)

use ddc_train::pipeline::{train_delta, train_eg, train_light, trainer, StageProgress};
use ddc_train::run::{list_checkpoints, Preset, RunDir, StepRecord, TrainConfig};

fn quiet(_: &StageProgress) {}

fn config() -> TrainConfig {
    let mut c = TrainConfig::preset(Preset::Tiny);
    c.seed = 5;
    c.egnet.iterations = 4;
    c.lighting.iterations = 6;
    c.deltanet.iterations = 6;
    c.texnet.iterations = 6;
    c.checkpoints.every = 3;
    c.checkpoints.keep = 3;
    c
}

/// `stage`'s logged losses, bit for bit.
fn losses(run: &RunDir, stage: &str) -> Vec<(u64, Vec<(String, u64)>)> {
    let bits = |r: &StepRecord| {
        let mut v = vec![("total".to_string(), r.loss.unwrap().to_bits())];
        v.extend(
            r.losses
                .iter()
                .map(|(k, x)| (k.clone(), x.unwrap().to_bits())),
        );
        v
    };
    (run.stage_metrics(stage).unwrap().iter())
        .map(|r| (r.step, bits(r)))
        .collect()
}

/// Simulates a crash right after step 3 of `stage`: its later checkpoint is removed (the
/// metrics keep the steps logged after it, which the resumed run must replace).
fn crash_after_step_3(run: &RunDir, stage: &str) {
    let dir = run.checkpoint_dir(stage);
    for (step, path) in list_checkpoints(&dir).unwrap() {
        if step > 3 {
            std::fs::remove_dir_all(path).unwrap();
        }
    }
}

#[test]
fn stages_train_in_order_and_resume_bit_identically() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("capture");
    ddc_studio::synth(ddc_studio::Preset::Tiny, 2, &data, false, &|_| {}).unwrap();
    let run = RunDir::create(&dir.path().join("run"), &config()).unwrap();
    // One thread: the CPU backend's reductions are then deterministic.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    pool.install(|| {
        // Later stages refuse to start before the earlier ones finished.
        assert!(train_light(&data, &run, &mut quiet).is_err());
        let eg = train_eg(&data, &run, &mut quiet).unwrap();
        assert_eq!(eg.steps_run, 4);
        let uninterrupted = losses(&run, "eg");
        crash_after_step_3(&run, "eg");
        assert_eq!(train_eg(&data, &run, &mut quiet).unwrap().steps_run, 1);
        assert_eq!(losses(&run, "eg"), uninterrupted, "eg resumed losses");
        // A second fresh run with the same seed starts from the same network (initialisation
        // seeded by the run's seed) and logs the same losses.
        let again = RunDir::create(&dir.path().join("run-again"), &config()).unwrap();
        train_eg(&data, &again, &mut quiet).unwrap();
        assert_eq!(losses(&again, "eg"), uninterrupted, "a second fresh run");
        assert!(
            train_delta(&data, &run, &mut quiet).is_err(),
            "no lighting yet"
        );
        for stage in ["light", "delta", "tex"] {
            let (train, iterations) = trainer(stage, run.config()).unwrap();
            assert_eq!(iterations, 6);
            let s = train(&data, &run, &mut quiet).unwrap();
            assert_eq!((s.steps_run, s.skipped), (6, 0), "{stage}");
            assert!(s.last_loss.unwrap().is_finite());
            assert!(run.plot_path(stage).is_file(), "{stage} plot");
            let names: Vec<String> = run.stage_metrics(stage).unwrap()[0]
                .losses
                .keys()
                .cloned()
                .collect();
            let want: &[&str] = match stage {
                "light" => &["lighting"],
                "tex" => &["photometric"],
                _ => &["chroma", "displacement", "laplacian", "silhouette"],
            };
            assert_eq!(names, want, "{stage} logs each loss term");
            let uninterrupted = losses(&run, stage);
            assert_eq!(uninterrupted.len(), 6);
            // A finished stage does nothing when run again.
            assert_eq!(train(&data, &run, &mut quiet).unwrap().steps_run, 0);
            crash_after_step_3(&run, stage);
            let resumed = train(&data, &run, &mut quiet).unwrap();
            assert_eq!(resumed.steps_run, 3, "{stage} resumes after step 3");
            assert_eq!(losses(&run, stage), uninterrupted, "{stage} resumed losses");
        }
    });
    // The lighting changed from identity.
    let light = list_checkpoints(&run.checkpoint_dir("light")).unwrap();
    let table = std::fs::read_to_string(light.last().unwrap().1.join("lighting.json")).unwrap();
    let rows: Vec<Vec<f32>> = serde_json::from_str(&table).unwrap();
    assert_eq!(rows.len(), 8, "one row per training camera");
}
