//! Paths a project names that lead outside its repository: refused with an
//! error at the srtr.toml value that names them, never read, quoted or
//! written, unless the user allows it for the run. Binary text is never
//! quoted, even when allowed.

use std::path::{Path, PathBuf};
use std::process::Output;

use crate::common;
use crate::{bounded_in, bounded_with, expect, rewrite};

/// A fig3 project that is a repository of its own (a `.git` folder in it),
/// in a folder that holds a secret file beside it.
fn repository(name: &str) -> (PathBuf, PathBuf) {
    let outer = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("hostile_paths_{name}"));
    let _ = std::fs::remove_dir_all(&outer);
    let repo = outer.join("repo");
    common::copy_dir(&common::root().join("samples/fig3"), &repo);
    std::fs::create_dir_all(repo.join(".git")).expect("mkdir");
    let secret = outer.join("secret.yaml");
    std::fs::write(
        &secret,
        "attacker:\n  ros__parameters:\n    maxDist: 80.0  # TOKEN=hunter2\n",
    )
    .expect("writes");
    (repo, secret)
}

/// `srtr ARGS…` in `dir` with `SRTR_ALLOW_OUTSIDE` set to `allow` (or
/// removed) and a secret in the environment, bounded like
/// [`crate::bounded`].
fn run(dir: &Path, args: &[&str], allow: Option<&str>) -> Output {
    bounded_with(
        dir,
        args,
        &[
            ("SECRET_TOKEN", Some("hunter2-from-the-environment")),
            ("SRTR_ALLOW_OUTSIDE", allow),
        ],
    )
}

fn text(output: &Output) -> String {
    format!("{}{}", common::stdout(output), common::stderr(output))
}

#[test]
fn a_machine_outside_the_repository_is_not_read_nor_quoted() {
    let (repo, _) = repository("environ");
    rewrite(&repo.join("srtr.toml"), |text| {
        text.replace(
            "machine = \"attacker.rsm\"",
            "machine = \"/proc/self/environ\"",
        )
    });
    for format in ["human", "json", "github"] {
        let output = run(&repo, &["check", ".", "--format", format], None);
        expect(
            &output,
            1,
            &[
                "/proc/self/environ",
                "is outside the repository",
                "srtr.toml",
            ],
        );
        assert!(
            !text(&output).contains("hunter2"),
            "the environment is quoted:\n{}",
            text(&output)
        );
    }
    // Allowed, it is read, but as what it is: not text, so not quoted.
    let output = run(&repo, &["check", "."], Some("1"));
    assert!(!text(&output).contains("hunter2"), "{}", text(&output));
    assert!(
        text(&output).contains("it is not text (a NUL byte"),
        "{}",
        text(&output)
    );
}

#[test]
fn parameters_files_and_traces_outside_are_refused_and_links_are_followed() {
    let (repo, secret) = repository("deploy");
    let with_deploy = |file: &str| {
        rewrite(&repo.join("srtr.toml"), |text| {
            let kept = text
                .split("\n[deploy]")
                .next()
                .unwrap_or_default()
                .to_owned();
            format!("{kept}\n[deploy]\nfile = \"{file}\"\nnode = \"attacker\"\n")
        });
    };
    with_deploy("/etc/passwd");
    let output = run(&repo, &["check", "."], None);
    expect(&output, 1, &["`/etc/passwd` is outside the repository"]);
    assert!(!text(&output).contains("root:"), "{}", text(&output));
    // Allowed, /etc/passwd is read but not quoted: it is no parameters file.
    let output = run(&repo, &["--allow-outside", "check", "."], None);
    expect(&output, 1, &["expected a ROS 2 parameters file"]);
    assert!(!text(&output).contains("root:"), "{}", text(&output));

    with_deploy("../secret.yaml");
    let output = run(&repo, &["check", "."], None);
    expect(&output, 1, &["secret.yaml", "is outside the repository"]);
    assert!(!text(&output).contains("hunter2"), "{}", text(&output));

    // Through a link inside the repository: refused, and `--write` leaves
    // the file it points at alone.
    std::os::unix::fs::symlink(&secret, repo.join("params.yaml")).expect("links");
    with_deploy("params.yaml");
    let before = std::fs::read(&secret).expect("reads");
    let output = run(
        &repo,
        &["repair", ".", "--correct", "run1:5=KICK", "--write"],
        None,
    );
    expect(&output, 2, &["params.yaml", "it resolves to", "outside"]);
    assert_eq!(std::fs::read(&secret).expect("reads"), before);
    let machine = std::fs::read_to_string(repo.join("attacker.rsm")).expect("reads");
    assert!(machine.contains("param maxDist = 80"), "{machine}");

    // A trace outside, named directly or through `..`.
    rewrite(&repo.join("srtr.toml"), |text| {
        text.replace(
            "run1 = \"traces/run1.jsonl\"",
            "run1 = \"../../../../../../../../../../etc/hostname\"",
        )
    });
    let output = run(&repo, &["check", "."], None);
    expect(&output, 1, &["etc/hostname", "is outside the repository"]);
}

#[test]
fn a_sibling_package_of_the_same_repository_is_the_normal_case() {
    let (repo, _) = repository("sibling");
    // The project one package down, its parameters file in another.
    let package = repo.join("srtr_pkg");
    std::fs::create_dir_all(package.join("traces")).expect("mkdir");
    for file in ["attacker.rsm", "srtr.toml", "traces/run1.jsonl"] {
        std::fs::rename(repo.join(file), package.join(file)).expect("moves");
    }
    let config = repo.join("robot_bringup/config");
    std::fs::create_dir_all(&config).expect("mkdir");
    std::fs::write(
        config.join("attacker.yaml"),
        "attacker:\n  ros__parameters:\n    maxDist: 80.0\n",
    )
    .expect("writes");
    rewrite(&package.join("srtr.toml"), |text| {
        format!(
            "{text}\n[deploy]\nfile = \"../robot_bringup/config/attacker.yaml\"\nnode = \"attacker\"\n"
        )
    });
    let output = bounded_in(&package, &["check", "."]);
    // The one finding is fig3's violated correction, not a path.
    expect(&output, 1, &["violated-correction"]);
    assert!(!text(&output).contains("outside"), "{}", text(&output));
    let output = bounded_in(&package, &["repair", ".", "--write", "--format", "json"]);
    expect(&output, 0, &["\"repaired\""]);
    let yaml = std::fs::read_to_string(config.join("attacker.yaml")).expect("reads");
    assert!(
        !yaml.contains("80.0\n"),
        "the bound value is rewritten: {yaml}"
    );
}
