//! The view on the samples: the machine as given, not as on disk, and the
//! repair plan's write order.

use std::path::Path;
use std::sync::Arc;

use super::*;
use crate::diagnostic::Code;

fn host(sample: &str) -> Arc<ProjectHost> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(sample);
    Arc::new(ProjectHost::load(&root.join("srtr.toml"), None, None))
}

fn codes(view: &ProjectView) -> Vec<Code> {
    let said = view.project_diagnostics();
    said.project.iter().map(|d| d.code).collect()
}

#[test]
fn the_machine_given_is_the_one_checked() {
    let host = host("samples/fig3");
    let on_disk = ProjectView::new(host.clone(), MachineInput::Disk, None);
    assert_eq!(codes(&on_disk), [Code::ViolatedCorrection]);
    // An unsaved buffer with a syntax error: nothing is read from disk.
    let machine = ViewMachine::analyze("machine Attacker {".to_owned());
    let unsaved = ProjectView::new(host, MachineInput::Open(machine), None);
    assert_eq!(codes(&unsaved), [Code::UncheckedCorrections]);
    assert_eq!(unsaved.project_diagnostics().corrections, 0);
}

#[test]
fn the_plan_writes_the_parameters_file_first() {
    let view = ProjectView::new(host("tests/fixtures/deploy"), MachineInput::Disk, None);
    let plan = view.repair(RepairRequest::default(), None).expect("a plan");
    let order: Vec<&str> = plan
        .write_order()
        .expect("the file binds")
        .iter()
        .filter_map(|f| f.path.file_name()?.to_str())
        .collect();
    assert_eq!(order, ["attacker.yaml", "attacker.rsm"]);
    let deployed = plan
        .deployed
        .as_ref()
        .expect("[deploy]")
        .as_ref()
        .expect("binds");
    assert_eq!(deployed.values.len(), 1, "{:?}", deployed.values);
    assert_eq!(deployed.values[0].name, "kick.max_dist");
}
