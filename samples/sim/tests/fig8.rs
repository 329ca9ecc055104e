//! The CI-sized Figure 8: the heat map is drawn, and the repaired attacker
//! succeeds from more of the field than the baseline.

use srtr_sim::experiments::{self, Fig8Config};
use srtr_sim::progress::Progress;

#[test]
fn quick_fig8_draws_and_the_repair_covers_more_of_the_field() {
    let fig = experiments::fig8(&Fig8Config::quick(1), Progress::hidden()).expect("runs");
    assert_eq!(fig.corrections.len(), 2);
    assert!(
        fig.cells
            .iter()
            .all(|c| (0.0..=1.0).contains(&c.2) && (0.0..=1.0).contains(&c.3))
    );
    assert!(
        fig.repaired >= fig.baseline + 0.2,
        "baseline {} repaired {}",
        fig.baseline,
        fig.repaired
    );
    let dir = tempfile::tempdir().expect("a temporary directory");
    let path = dir.path().join("fig8.svg");
    fig.draw(&path).expect("draws");
    let svg = std::fs::read_to_string(&path).expect("reads back");
    assert!(svg.contains("SRTR-adjusted parameters"));
}
