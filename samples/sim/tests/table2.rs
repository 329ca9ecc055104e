//! The CI-sized Table 2: on every machine, SRTR's repaired parameters must
//! beat the baseline on held-out test scenarios by a clear margin, and the
//! run must be reproducible from its seed.

use srtr_sim::experiments::{self, MachineKind, Table2Config};
use srtr_sim::progress::Progress;

#[test]
fn quick_table2_repairs_every_machine() {
    let config = Table2Config::quick(1);
    let rows = experiments::table2(&MachineKind::ALL, &config, Progress::hidden())
        .expect("the quick Table 2 runs");
    assert_eq!(rows.len(), 3);
    for row in &rows {
        let name = row.machine.name();
        assert!((0.0..=1.0).contains(&row.baseline), "{name}: {row:?}");
        assert!((0.0..=1.0).contains(&row.repaired), "{name}: {row:?}");
        assert_eq!(row.scenarios, config.scenarios);
        assert_eq!(row.corrections, row.machine.paper_corrections(), "{name}");
        assert!(
            !row.changes.is_empty(),
            "{name}: the repair changed nothing"
        );
        assert!(
            row.repaired >= row.baseline + 0.3,
            "{name}: repaired {} does not clearly beat baseline {}",
            row.repaired,
            row.baseline
        );
        // The reality gap: the baseline works where it was tuned.
        assert!(
            row.baseline_tuning_world >= row.baseline + 0.3,
            "{name}: {row:?}"
        );
    }
}

#[test]
fn the_same_seed_gives_the_same_table() {
    let config = Table2Config {
        scenarios: 20,
        ..Table2Config::quick(7)
    };
    let run = || {
        experiments::table2(&[MachineKind::Deflector], &config, Progress::hidden())
            .expect("runs")
            .into_iter()
            .map(|r| {
                (
                    r.baseline,
                    r.repaired,
                    r.corrections,
                    format!("{:?}", r.changes),
                )
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(run(), run());
}
