//! Start sets: the shipped data files, the sampler and the specification's printed tables agree, and
//! the sampler honours its constraints for any seed.

use mwm_pipe::maze::env::{sample_start, StartRule};
use mwm_pipe::maze::rng::Mt19937;
use mwm_pipe::maze::starts::{parse_csv, read_csv, StartSet};
use mwm_pipe::maze::Pose;
use proptest::prelude::*;
use std::f64::consts::PI;
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn shipped_files_equal_the_regenerated_sets() {
    for set in StartSet::ALL {
        let path = root().join("data/reference/starts").join(set.file_name());
        let shipped = read_csv(&path).unwrap();
        assert_eq!(shipped, set.generate(), "{}", path.display());
    }
}

fn printed_table(name: &str) -> Vec<Pose> {
    let text = std::fs::read_to_string(root().join("tests/fixtures").join(name)).unwrap();
    let body: String = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| format!("{l}\n"))
        .collect();
    parse_csv(&body, name).unwrap()
}

#[test]
fn sampler_reproduces_appendix_b_tables() {
    for (set, file) in [
        (StartSet::Evaluation, "appendix_b1_evaluation.csv"),
        (
            StartSet::RepresentationRandom,
            "appendix_b2_representation_random.csv",
        ),
    ] {
        let printed = printed_table(file);
        let ours = set.generate();
        assert_eq!(printed.len(), ours.len());
        for (i, (p, o)) in printed.iter().zip(&ours).enumerate() {
            for (a, b) in [(p.x, o.x), (p.y, o.y), (p.theta, o.theta)] {
                assert!(
                    (a - b).abs() <= 5e-7,
                    "{file} row {i}: printed {a}, sampled {b}"
                );
            }
        }
    }
}

proptest! {
    #[test]
    fn code_starts_respect_their_constraints(seed in any::<u32>()) {
        let mut rng = Mt19937::new(seed);
        for _ in 0..50 {
            let p = sample_start(&mut rng, StartRule::Code);
            prop_assert!((4.0..296.0).contains(&p.x) && (4.0..296.0).contains(&p.y));
            prop_assert!(((250.0 - p.x).powi(2) + (70.0 - p.y).powi(2)).sqrt() > 30.0);
            prop_assert!((-PI..PI).contains(&p.theta));
        }
    }

    #[test]
    fn paper_text_starts_respect_their_constraints(seed in any::<u32>()) {
        let mut rng = Mt19937::new(seed);
        for _ in 0..50 {
            let p = sample_start(&mut rng, StartRule::PaperText);
            prop_assert!((30.0..270.0).contains(&p.x) && (30.0..270.0).contains(&p.y));
            prop_assert!(((240.0 - p.x).powi(2) + (60.0 - p.y).powi(2)).sqrt() > 50.0);
            prop_assert!((-PI..PI).contains(&p.theta));
        }
    }
}

#[test]
fn code_starts_cover_the_whole_rim_band() {
    // Starts may lie as close as 3 units to a wall face: over many draws some fall in each band.
    let mut rng = Mt19937::new(0);
    let starts: Vec<Pose> = (0..20_000)
        .map(|_| sample_start(&mut rng, StartRule::Code))
        .collect();
    assert!(starts.iter().any(|p| p.x < 6.0));
    assert!(starts.iter().any(|p| p.y > 294.0));
    let near_goal = starts
        .iter()
        .map(|p| ((250.0 - p.x).powi(2) + (70.0 - p.y).powi(2)).sqrt())
        .fold(f64::INFINITY, f64::min);
    assert!(near_goal > 30.0 && near_goal < 31.0, "{near_goal}");
}
