//! Files that are not regular files, or too large: a clear error naming the
//! file and what it is, never a block or a read without bound.

use crate::common::arg;
use crate::{bounded, expect, fig3, mkfifo};

#[test]
fn a_fifo_machine_is_refused_not_waited_on() {
    let dir = fig3("files_fifo_machine");
    let fifo = dir.join("fifo.rsm");
    mkfifo(&fifo);
    for command in ["check", "params", "fmt"] {
        let mut args = vec![command, arg(&fifo)];
        if command == "fmt" {
            args.push("--check");
        }
        let output = bounded(&args);
        expect(
            &output,
            2,
            &["fifo.rsm", "a FIFO (named pipe), not a regular file"],
        );
    }
}

#[test]
fn dev_zero_as_a_machine_is_refused_directly_and_through_links() {
    let dir = fig3("files_dev_zero");
    let output = bounded(&["check", "/dev/zero"]);
    expect(
        &output,
        2,
        &["/dev/zero", "a character device, not a regular file"],
    );
    // A `*.rsm` link met by the folder walk: the other files are still
    // checked and reported.
    std::os::unix::fs::symlink("/dev/zero", dir.join("zero.rsm")).expect("links");
    let output = bounded(&["check", arg(&dir)]);
    expect(
        &output,
        2,
        &[
            "zero.rsm",
            "a character device, not a regular file",
            "violated-correction",
        ],
    );
    let output = bounded(&["params", arg(&dir.join("zero.rsm"))]);
    expect(&output, 2, &["zero.rsm", "a character device"]);
}

#[test]
fn a_trace_that_is_a_fifo_or_a_device_is_refused() {
    for (name, make) in [
        ("fifo", None),
        ("zero", Some("/dev/zero")),
        ("null", Some("/dev/null")),
    ] {
        let dir = fig3(&format!("files_trace_{name}"));
        let trace = dir.join("traces/run1.jsonl");
        std::fs::remove_file(&trace).expect("removes");
        match make {
            None => mkfifo(&trace),
            Some(device) => std::os::unix::fs::symlink(device, &trace).expect("links"),
        }
        // A link to a device leads outside the repository: refused as
        // that first, and as what it is when allowed.
        let allow: &[&str] = match make {
            None => &[],
            Some(_) => {
                let output = bounded(&["check", arg(&dir)]);
                expect(&output, 1, &["run1.jsonl", "is outside the repository"]);
                &["--allow-outside"]
            }
        };
        let output = bounded(&[allow, &["check", arg(&dir)]].concat());
        expect(
            &output,
            1,
            &["cannot read trace `run1`", "not a regular file"],
        );
        let output = bounded(&[allow, &["repair", arg(&dir)]].concat());
        expect(&output, 2, &["run1.jsonl", "not a regular file"]);
        let output = bounded(&["trace", "info", arg(&trace)]);
        expect(&output, 2, &["run1.jsonl", "not a regular file"]);
    }
}

#[test]
fn files_over_their_cap_are_refused_with_the_cap() {
    let dir = fig3("files_caps");
    let machine = dir.join("attacker.rsm");
    let mut text = std::fs::read_to_string(&machine).expect("reads");
    let comment = format!("// {}\n", "x".repeat(1 << 20));
    while text.len() <= 16 << 20 {
        text.push_str(&comment);
    }
    std::fs::write(&machine, &text).expect("writes");
    let output = bounded(&["check", arg(&machine)]);
    expect(
        &output,
        2,
        &["attacker.rsm", "larger than the 16 MiB a machine may be"],
    );

    let dir = fig3("files_caps_line");
    let trace = dir.join("traces/run1.jsonl");
    let mut line = String::from("{\"t\": 9, \"state\": \"GOTO\", \"pad\": \"");
    line.push_str(&"x".repeat(17 << 20));
    line.push_str("\"}\n");
    let mut file = std::fs::OpenOptions::new()
        .append(true)
        .open(&trace)
        .expect("opens");
    std::io::Write::write_all(&mut file, line.as_bytes()).expect("appends");
    let output = bounded(&["trace", "info", arg(&trace)]);
    expect(
        &output,
        2,
        &[
            "run1.jsonl:10",
            "longer than 16 MiB, the most one element may be",
        ],
    );
}
