//! The files `--write` touches: a user's edit made meanwhile is never
//! overwritten, permissions are respected, hard links kept, and nothing is
//! left behind.

use std::os::unix::fs::{MetadataExt, PermissionsExt};

use crate::common::arg;
use crate::{bounded, expect, fig3};

#[test]
fn a_read_only_machine_is_not_replaced() {
    let dir = fig3("write_read_only");
    let machine = dir.join("attacker.rsm");
    let before = std::fs::read(&machine).expect("reads");
    std::fs::set_permissions(&machine, std::fs::Permissions::from_mode(0o444)).expect("chmod");
    let output = bounded(&["repair", arg(&dir), "--write"]);
    expect(&output, 2, &["cannot write", "attacker.rsm", "read-only"]);
    assert_eq!(std::fs::read(&machine).expect("reads"), before);
    assert_eq!(
        std::fs::metadata(&machine)
            .expect("stat")
            .permissions()
            .mode()
            & 0o777,
        0o444
    );
    let output = bounded(&["fmt", arg(&machine)]);
    // Already formatted: nothing to write, so nothing refused.
    assert_eq!(
        output.status.code(),
        Some(0),
        "{}",
        crate::common::stderr(&output)
    );
}

#[test]
fn a_hard_linked_machine_keeps_its_links() {
    let dir = fig3("write_hard_link");
    let machine = dir.join("attacker.rsm");
    let other = dir.join("linked.rsm.bak");
    std::fs::hard_link(&machine, &other).expect("links");
    let output = bounded(&["repair", arg(&dir), "--write"]);
    expect(&output, 0, &["maxDist"]);
    let text = std::fs::read_to_string(&machine).expect("reads");
    assert!(text.contains("maxDist = 80.01"), "{text}");
    assert_eq!(std::fs::read_to_string(&other).expect("reads"), text);
    assert_eq!(std::fs::metadata(&machine).expect("stat").nlink(), 2);
}

#[test]
fn nothing_is_left_beside_the_file_and_stale_temporaries_go() {
    let dir = fig3("write_temporaries");
    // What a `kill -9` mid-write leaves: a temporary of a process that is
    // gone (pid 2^22 + 1 is above Linux's pid_max default).
    let stale = dir.join(".attacker.rsm.srtr-tmp-4194305-0");
    std::fs::write(&stale, "half").expect("writes");
    let output = bounded(&["repair", arg(&dir), "--write"]);
    expect(&output, 0, &["maxDist"]);
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .expect("lists")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["attacker.rsm", "srtr.toml", "traces"]);
}

#[test]
fn convert_writes_through_a_link_as_repair_does_and_never_names_its_temporary() {
    let dir = fig3("write_convert_link");
    let trace = dir.join("traces/run1.jsonl");
    let target = dir.join("kept/out.mcap");
    std::fs::create_dir_all(dir.join("kept")).expect("mkdir");
    std::fs::write(&target, "old").expect("writes");
    let link = dir.join("out.mcap");
    std::os::unix::fs::symlink(&target, &link).expect("links");
    let output = bounded(&["trace", "convert", arg(&trace), arg(&link), "--force"]);
    expect(&output, 0, &["wrote"]);
    assert!(
        std::fs::symlink_metadata(&link)
            .expect("stat")
            .file_type()
            .is_symlink(),
        "the link is kept"
    );
    assert!(
        std::fs::read(&target)
            .expect("reads")
            .starts_with(b"\x89MCAP0\r\n"),
        "the file it names is the new trace"
    );

    let missing = dir.join("no/such/folder/out.jsonl");
    let output = bounded(&["trace", "convert", arg(&trace), arg(&missing)]);
    expect(&output, 2, &["no/such/folder/out.jsonl"]);
    let text = crate::common::stderr(&output);
    assert!(!text.contains("srtr-tmp"), "{text}");
}
