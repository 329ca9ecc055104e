use std::path::Path;

use expect_test::{Expect, expect};

use super::*;
use crate::project;

const MACHINE: &str = "machine Attacker {
  states GOTO, KICK;
  input d: num;
  param aimMargin = pi / 50;
  param maxDist = 80 in [0, 500];
  param kickTimeout = 2;
  transition {
    if (d < maxDist && d > aimMargin && d > kickTimeout) { return KICK; }
    return GOTO;
  }
}
";

fn machine() -> Machine {
    let analysis = crate::analyze(MACHINE);
    assert!(!analysis.has_errors(), "{:?}", analysis.diagnostics);
    analysis.machine.expect("a machine")
}

/// A project whose `[deploy]` is `deploy` (the lines after the header).
fn project(deploy: &str) -> Project {
    let text = format!("machine = \"attacker.rsm\"\n\n[deploy]\n{deploy}");
    match project::parse(Path::new("srtr.toml"), &text) {
        Ok(project) => project,
        Err(error) => panic!("{error}"),
    }
}

fn file(yaml: &str) -> ParamsFile {
    ParamsFile::parse(Path::new("config/attacker.yaml"), yaml.to_owned())
}

const NODE: &str = "file = \"config/attacker.yaml\"\nnode = \"attacker\"\n";

/// What `yaml` binds for the project of `deploy`: each bound parameter
/// with its value and the text of its scalar, then the warnings, or every
/// error with the text its span covers.
fn check_bind(deploy: &str, yaml: &str, expect: Expect) {
    let project = project(deploy);
    let file = file(yaml);
    let machine = machine();
    let shown = match bind(&project, &machine, &file) {
        Ok(binding) => {
            let mut shown: String = binding
                .bound
                .iter()
                .map(|b| {
                    format!(
                        "{} = {} as `{}` at {:?}\n",
                        machine.param(b.param).name,
                        b.value,
                        b.name,
                        &yaml[b.scalar.span.range()]
                    )
                })
                .collect();
            if shown.is_empty() {
                shown = "nothing bound\n".to_owned();
            }
            for warning in &binding.warnings {
                shown += &format!(
                    "warning[{}]: {}\n  at `{}`\n",
                    warning.code,
                    warning.message,
                    &yaml[warning.span.range()]
                );
            }
            shown
        }
        Err(errors) => errors
            .iter()
            .map(|e| {
                let source = match e.place {
                    Place::Project => project.source.as_str(),
                    Place::Parameters => yaml,
                };
                let covered = e.span.map_or("", |s| &source[s.range()]);
                format!("{e}\n  at `{covered}`\n")
            })
            .collect(),
    };
    expect.assert_eq(&shown);
}

#[test]
fn the_node_key_may_be_plain_absolute_or_nested_namespaces() {
    let params = "  ros__parameters:\n    maxDist: 80.5\n";
    for yaml in [
        format!("attacker:\n{params}"),
        format!("/attacker:\n{params}"),
        format!("\"/attacker\":\n{params}"),
    ] {
        check_bind(
            NODE,
            &yaml,
            expect![[r#"
                maxDist = 80.5 as `maxDist` at "80.5"
            "#]],
        );
    }
    let namespaced = "file = \"config/attacker.yaml\"\nnode = \"/robot1/attacker\"\n";
    for yaml in [
        "/robot1/attacker:\n  ros__parameters:\n    maxDist: 81.0\n",
        "robot1:\n  attacker:\n    ros__parameters:\n      maxDist: 81.0\n",
        "/robot1:\n  attacker:\n    ros__parameters: {maxDist: 81.0}\n",
    ] {
        check_bind(
            namespaced,
            yaml,
            expect![[r#"
                maxDist = 81 as `maxDist` at "81.0"
            "#]],
        );
    }
}

#[test]
fn the_wildcard_applies_to_every_node_and_the_nodes_own_values_win() {
    let yaml = "attacker:\n  ros__parameters:\n    maxDist: 82.0\n\
                /**:\n  ros__parameters:\n    maxDist: 1.0\n    kickTimeout: 3\n";
    check_bind(
        NODE,
        yaml,
        expect![[r#"
            maxDist = 82 as `maxDist` at "82.0"
            kickTimeout = 3 as `kickTimeout` at "3"
            warning[param-wildcard]: `kickTimeout` of node `attacker` is found only under `/**`, which applies to every node it matches: `srtr repair --write` rewrites it for all of them
              at `3`
        "#]],
    );
    // `node = "/**"` is the wildcard's section itself.
    check_bind(
        "file = \"config/attacker.yaml\"\nnode = \"/**\"\n",
        yaml,
        expect![[r#"
            maxDist = 1 as `maxDist` at "1.0"
            kickTimeout = 3 as `kickTimeout` at "3"
        "#]],
    );
    // `/*/attacker` matches a node in any one namespace.
    check_bind(
        "file = \"config/attacker.yaml\"\nnode = \"/robot1/attacker\"\n",
        "/*/attacker:\n  ros__parameters:\n    maxDist: 83.0\n",
        expect![[r#"
            maxDist = 83 as `maxDist` at "83.0"
            warning[param-wildcard]: `maxDist` of node `/robot1/attacker` is found only under `/*/attacker`, which applies to every node it matches: `srtr repair --write` rewrites it for all of them
              at `83.0`
        "#]],
    );
}

#[test]
fn dotted_names_are_nested_mappings_or_dotted_keys() {
    let deploy = format!("{NODE}[deploy.names]\nmaxDist = \"kick.max_dist\"\n");
    for yaml in [
        "attacker:\n  ros__parameters:\n    kick:\n      max_dist: 84.0\n",
        "attacker:\n  ros__parameters:\n    kick.max_dist: 84.0\n",
        "attacker:\n  ros__parameters:\n    kick: {max_dist: 84.0, other: true}\n",
        "attacker:\n  ros__parameters.kick:\n    max_dist: 84.0\n",
    ] {
        let expected = if yaml.contains("ros__parameters.kick") {
            expect![[r#"
                config/attacker.yaml:3:15: `max_dist` is a scalar; expected a node name (or namespace) holding `ros__parameters`
                  at `84.0`
            "#]]
        } else {
            expect![[r#"
                maxDist = 84 as `kick.max_dist` at "84.0"
            "#]]
        };
        check_bind(&deploy, yaml, expected);
    }
}

#[test]
fn only_the_parameters_the_file_holds_are_bound() {
    check_bind(
        NODE,
        "attacker:\n  ros__parameters:\n    aimMargin: '0.07'\n    speed: fast\n",
        expect![[r#"
            nothing bound
            warning[param-quoted]: `aimMargin` is the string "0.07" (quoted), which ROS loads as a string, not a number: it is not bound to the parameter `aimMargin` of `Attacker`, and repairs do not rewrite it
              at `'0.07'`
        "#]],
    );
    check_bind(
        NODE,
        "attacker:\n  ros__parameters: {}\n",
        expect![[r#"
            nothing bound
        "#]],
    );
}

#[test]
fn not_a_parameters_file() {
    check_bind(
        NODE,
        "- 1\n- 2\n",
        expect![[r#"
            config/attacker.yaml: expected a ROS 2 parameters file: node names mapping to `ros__parameters` (`attacker: {ros__parameters: {max_dist: 80.0}}`), found a sequence
              at ``
        "#]],
    );
    check_bind(
        NODE,
        "# nothing yet\n",
        expect![[r#"
            config/attacker.yaml:1:1: the file holds no YAML document; expected a ROS 2 parameters file: node names mapping to `ros__parameters` (`attacker: {ros__parameters: {max_dist: 80.0}}`)
              at ``
        "#]],
    );
    check_bind(
        NODE,
        "maxDist: 80.0\n",
        expect![[r#"
            config/attacker.yaml:1:10: `maxDist` is a scalar; expected a node name (or namespace) holding `ros__parameters`
              at `80.0`
        "#]],
    );
    check_bind(
        NODE,
        "ros__parameters:\n  maxDist: 80.0\n",
        expect![[r#"
            config/attacker.yaml:1:1: `ros__parameters` at the top level; it belongs under a node name (`attacker: {ros__parameters: …}`, or `/**` for every node)
              at `ros__parameters`
        "#]],
    );
    check_bind(
        NODE,
        "attacker:\n  ros__parameters: [1]\n",
        expect![[r#"
            config/attacker.yaml:2:20: `ros__parameters` of node `/attacker` must be a mapping of parameter names to values, found a sequence
              at `[1]`
        "#]],
    );
    check_bind(
        NODE,
        "attacker:\n  ros__parameters:\n    maxDist: [80\n",
        expect![[r#"
            config/attacker.yaml:4:1: invalid YAML: while parsing a flow sequence, expected ',' or ']'
              at ``
        "#]],
    );
}

#[test]
fn no_section_for_the_node_lists_the_nodes() {
    // Misspelt: the name spelled alike.
    check_bind(
        "file = \"config/attacker.yaml\"\nnode = \"atacker\"\n",
        "attacker:\n  ros__parameters: {maxDist: 1.0}\n",
        expect![[r#"
            srtr.toml:5:8: config/attacker.yaml has no section for node `atacker` (/atacker); it has `/attacker`; did you mean `node = "/attacker"`?
              at `"atacker"`
        "#]],
    );
    // In two namespaces: which one is the user's to say.
    check_bind(
        NODE,
        "/robot1/attacker:\n  ros__parameters: {maxDist: 1.0}\n/robot2/attacker:\n  ros__parameters: {maxDist: 1.0}\n",
        expect![[r#"
            srtr.toml:5:8: config/attacker.yaml has no section for node `attacker` (/attacker); it has `/robot1/attacker`, `/robot2/attacker`
              at `"attacker"`
        "#]],
    );
    // Only a wildcard of its own: the namespaced node is the one meant.
    check_bind(
        NODE,
        "/**:\n  ros__parameters: {use_sim_time: true}\n/robot1/attacker:\n  ros__parameters: {maxDist: 1.0}\n",
        expect![[r#"
            srtr.toml:5:8: config/attacker.yaml has no section of node `attacker` (/attacker) of its own, only `/**` for every node; did you mean `node = "/robot1/attacker"`?
              at `"attacker"`
        "#]],
    );
    check_bind(
        NODE,
        "defender:\n  ros__parameters: {maxDist: 1.0}\n/robot1/attacker:\n  ros__parameters: {maxDist: 1.0}\n",
        expect![[r#"
            srtr.toml:5:8: config/attacker.yaml has no section for node `attacker` (/attacker); it has `/defender`, `/robot1/attacker`; did you mean `node = "/robot1/attacker"`?
              at `"attacker"`
        "#]],
    );
}

#[test]
fn a_listed_name_the_file_lacks_is_an_error_at_the_entry() {
    check_bind(
        &format!("{NODE}[deploy.names]\nmaxDist = \"kick.maxdist\"\nkickTimeout = \"timeout\"\n"),
        "attacker:\n  ros__parameters:\n    kick:\n      max_dist: 80.0\n    speed: 2.0\n",
        expect![[r#"
            srtr.toml:7:11: `kick.maxdist` is not a parameter of node `attacker` in config/attacker.yaml; did you mean `kick.max_dist`?
              at `"kick.maxdist"`
            srtr.toml:8:15: `timeout` is not a parameter of node `attacker` in config/attacker.yaml; it has `kick.max_dist`, `speed`
              at `"timeout"`
        "#]],
    );
}

#[test]
fn a_listed_name_that_is_not_a_parameter_is_an_error() {
    check_bind(
        &format!("{NODE}[deploy.names]\nmaxDistance = \"kick.max_dist\"\n"),
        "attacker:\n  ros__parameters:\n    kick: {max_dist: 80.0}\n",
        expect![[r#"
            srtr.toml:7:1: `maxDistance` is not a parameter of `Attacker`; expected one of `aimMargin`, `maxDist`, `kickTimeout`
              at `maxDistance`
        "#]],
    );
}

#[test]
fn a_bound_value_that_is_not_a_number() {
    check_bind(
        NODE,
        "attacker:\n  ros__parameters:\n    maxDist: far\n    aimMargin: \"wide\"\n    kickTimeout: [1, 2]\n",
        expect![[r#"
            config/attacker.yaml:3:14: `maxDist` is `far`, not a finite number; it is bound to the parameter `maxDist` of `Attacker`
              at `far`
            config/attacker.yaml:4:16: `aimMargin` is the string "wide" (quoted, so ROS loads it as a string, not a number; write it plain to make it one), not a finite number; it is bound to the parameter `aimMargin` of `Attacker`
              at `"wide"`
            config/attacker.yaml:5:18: `kickTimeout` is a sequence, not a finite number; it is bound to the parameter `kickTimeout` of `Attacker`
              at `[1, 2]`
        "#]],
    );
    check_bind(
        NODE,
        "attacker:\n  ros__parameters:\n    maxDist: .inf\n    kickTimeout: true\n    aimMargin:\n",
        expect![[r#"
            config/attacker.yaml:3:14: `maxDist` is `.inf`, not a finite number; it is bound to the parameter `maxDist` of `Attacker`
              at `.inf`
            config/attacker.yaml:4:18: `kickTimeout` is `true`, not a finite number; it is bound to the parameter `kickTimeout` of `Attacker`
              at `true`
            config/attacker.yaml:5:14: `aimMargin` is empty, not a finite number; it is bound to the parameter `aimMargin` of `Attacker`
              at ``
        "#]],
    );
}

#[test]
fn a_file_that_cannot_be_read_is_blamed_on_the_file_key() {
    let project = project(NODE);
    let file = ParamsFile::read(Path::new("/nonexistent/attacker.yaml"));
    let check = check(&project, &file, Some((&machine(), MACHINE)));
    assert_eq!(check.project.len(), 1, "{check:?}");
    assert_eq!(
        &project.source[check.project[0].span.range()],
        "\"config/attacker.yaml\""
    );
    assert!(
        check.project[0]
            .message
            .starts_with("cannot read the parameters file: "),
        "{:?}",
        check.project
    );
}

/// The diagnostics of `yaml` against [`MACHINE`], each as
/// `file line:col code: message` with the text it covers.
fn check_diagnostics(deploy: &str, yaml: &str, expect: Expect) {
    let project = project(deploy);
    let file = file(yaml);
    let machine = machine();
    let check = check(&project, &file, Some((&machine, MACHINE)));
    let mut out = String::new();
    for (name, source, list) in [
        ("srtr.toml", project.source.as_str(), &check.project),
        ("config/attacker.yaml", yaml, &check.file),
        ("attacker.rsm", MACHINE, &check.machine),
    ] {
        let index = LineIndex::new(source);
        for d in list {
            let at = index.line_col(source, d.span.start);
            out += &format!(
                "{name}:{}:{} {}[{}]: {}\n  at `{}`\n",
                at.line,
                at.column,
                d.severity.as_str(),
                d.code,
                d.message,
                &source[d.span.range()]
            );
        }
    }
    expect.assert_eq(if out.is_empty() { "clean\n" } else { &out });
}

#[test]
fn drift_is_reported_at_both_places() {
    check_diagnostics(
        &format!("{NODE}[deploy.names]\nmaxDist = \"kick.max_dist\"\n"),
        "attacker:\n  ros__parameters:\n    kick: {max_dist: 80.01}  # tuned\n    aimMargin: 0.06283185307179587\n    kickTimeout: 2.0\n",
        expect![[r#"
            config/attacker.yaml:3:22 error[param-drift]: deployed `kick.max_dist` is 80.01, but `maxDist` is 80 in attacker.rsm:5:19
              at `80.01`
            attacker.rsm:5:19 error[param-drift]: `maxDist` is 80, but the deployed `kick.max_dist` is 80.01 in config/attacker.yaml:3:22
              at `80`
        "#]],
    );
}

#[test]
fn equal_values_within_the_tolerance_do_not_drift() {
    // pi / 50 written with all its digits, and with one digit more than
    // f64 holds; 2 written as 2.0.
    check_diagnostics(
        NODE,
        "attacker:\n  ros__parameters:\n    aimMargin: 0.062831853071795865\n    kickTimeout: 2.0\n    maxDist: \"80\"\n",
        expect![[r#"
            config/attacker.yaml:5:14 warning[param-quoted]: `maxDist` is the string "80" (quoted), which ROS loads as a string, not a number: it is not bound to the parameter `maxDist` of `Attacker`, and repairs do not rewrite it
              at `"80"`
        "#]],
    );
    assert!(!drifts(0.0, 0.0));
    assert!(!drifts(1.0, 1.0 + 1e-13));
    assert!(drifts(1.0, 1.0 + 1e-11));
    assert!(drifts(0.0, 1e-300));
}

#[test]
fn problems_go_to_their_files_and_a_machine_with_errors_checks_the_file_only() {
    check_diagnostics(
        NODE,
        "attacker:\n  ros__parameters:\n    maxDist: far\n",
        expect![[r#"
            config/attacker.yaml:3:14 error[invalid-project]: `maxDist` is `far`, not a finite number; it is bound to the parameter `maxDist` of `Attacker`
              at `far`
        "#]],
    );
    check_diagnostics(
        "file = \"config/attacker.yaml\"\nnode = \"defender\"\n",
        "attacker:\n  ros__parameters:\n    maxDist: 80.0\n",
        expect![[r#"
            srtr.toml:5:8 error[invalid-project]: config/attacker.yaml has no section for node `defender` (/defender); it has `/attacker`
              at `"defender"`
        "#]],
    );
    let project = project(NODE);
    let broken = file("attacker: [\n");
    let check = check(&project, &broken, None);
    assert_eq!(check.file.len(), 1, "{check:?}");
    let fine = file("attacker:\n  ros__parameters:\n    maxDist: far\n");
    assert_eq!(super::check(&project, &fine, None), Check::default());
}

/// `yaml` with `maxDist`, `aimMargin` and `kickTimeout` set to `values`
/// through [`Binding::edits`].
fn rewrite(yaml: &str, values: &[(&str, f64)]) -> String {
    let project = project(&format!(
        "{NODE}[deploy.names]\nmaxDist = \"kick.max_dist\"\n"
    ));
    let file = file(yaml);
    let machine = machine();
    let binding = bind(&project, &machine, &file).expect("binds");
    let values: Vec<(ParamId, f64)> = values
        .iter()
        .map(|(name, v)| (machine.param_named(name).expect("a parameter"), *v))
        .collect();
    let edits = binding.edits(&file, &values).expect("edits");
    crate::edit::apply(yaml, &edits)
}

#[test]
fn a_rewrite_changes_only_the_bound_scalars() {
    let yaml = "# Attacker, tuned on field B (2026-03-02)\r\n\
                attacker:\r\n\
                \x20 ros__parameters:\r\n\
                \x20   kick: {max_dist: 80.0, speed: 3}   # flow, with a comment\r\n\
                \x20   aimMargin: 0.06283185307179587  # a comment\r\n\
                \x20   kickTimeout: !!float 2 # tagged\r\n\
                \x20   other: 80.0\r\n";
    let rewritten = rewrite(
        yaml,
        &[
            ("maxDist", 80.01),
            ("aimMargin", 0.07),
            ("kickTimeout", 2.5),
        ],
    );
    let expected = "# Attacker, tuned on field B (2026-03-02)\r\n\
                    attacker:\r\n\
                    \x20 ros__parameters:\r\n\
                    \x20   kick: {max_dist: 80.01, speed: 3}   # flow, with a comment\r\n\
                    \x20   aimMargin: 0.07  # a comment\r\n\
                    \x20   kickTimeout: !!float 2.5 # tagged\r\n\
                    \x20   other: 80.0\r\n";
    assert_eq!(rewritten, expected);
    // Unchanged values and unbound parameters make no edit.
    assert_eq!(rewrite(yaml, &[("maxDist", 80.0)]), yaml);
}

#[test]
fn a_double_stays_a_double_and_an_integer_stays_an_integer() {
    let yaml = "attacker:\n  ros__parameters:\n    kick.max_dist: 80.0\n    kickTimeout: 2\n";
    assert_eq!(
        rewrite(yaml, &[("maxDist", 81.0), ("kickTimeout", 3.0)]),
        "attacker:\n  ros__parameters:\n    kick.max_dist: 81.0\n    kickTimeout: 3\n"
    );
    assert_eq!(
        rewrite(yaml, &[("maxDist", 1e-7)]),
        "attacker:\n  ros__parameters:\n    kick.max_dist: 1e-7\n    kickTimeout: 2\n"
    );
    // ROS loads `2` as an integer: a node that declares it so would fail to
    // load 2.25, so the rewrite is refused, saying how to make it a double.
    let project = project(&format!(
        "{NODE}[deploy.names]\nmaxDist = \"kick.max_dist\"\n"
    ));
    let machine = machine();
    let file = file(yaml);
    let binding = bind(&project, &machine, &file).expect("binds");
    let timeout = machine.param_named("kickTimeout").expect("a parameter");
    let error = binding
        .edits(&file, &[(timeout, 2.25)])
        .expect_err("a fraction into an integer");
    expect![[r#"
        config/attacker.yaml:4:18: cannot write 2.25 into `kickTimeout`: it is written as the integer `2`, so ROS loads it as an integer and a node that declares it so rejects a fraction; write it as `2.0` (and declare it a double in the node) to let repairs change it"#]]
    .assert_eq(&error.to_string());
    // Nor does a drift's quick fix offer it.
    let drift = Drift {
        param: timeout,
        name: "kickTimeout".to_owned(),
        deployed: 2.0,
        scalar: binding.get(timeout).expect("bound").scalar.clone(),
        machine: 2.25,
        machine_span: Span::empty(0),
    };
    assert_eq!(drift.file_edit(), None);
}

#[test]
fn quoted_and_str_tagged_values_are_strings_as_ros_loads_them() {
    check_bind(
        NODE,
        "attacker:\n  ros__parameters:\n    maxDist: \"80.0\"\n    aimMargin: !!str 0.06\n    kickTimeout: !!int 2\n",
        expect![[r#"
            kickTimeout = 2 as `kickTimeout` at "2"
            warning[param-quoted]: `aimMargin` is the string "0.06" (tagged `!!str`), which ROS loads as a string, not a number: it is not bound to the parameter `aimMargin` of `Attacker`, and repairs do not rewrite it
              at `0.06`
            warning[param-quoted]: `maxDist` is the string "80.0" (quoted), which ROS loads as a string, not a number: it is not bound to the parameter `maxDist` of `Attacker`, and repairs do not rewrite it
              at `"80.0"`
        "#]],
    );
    check_bind(
        NODE,
        "attacker:\n  ros__parameters:\n    maxDist: !!float 80\n    kickTimeout: !!int 2.5\n",
        expect![[r#"
            config/attacker.yaml:4:24: `kickTimeout` is `2.5`, not a finite number; it is bound to the parameter `kickTimeout` of `Attacker`
              at `2.5`
        "#]],
    );
}

#[test]
fn ros_doubles_always_have_a_decimal_point() {
    for (value, text) in [
        (80.0, "80.0"),
        (80.01, "80.01"),
        (-2.0, "-2.0"),
        (0.0, "0.0"),
        (1e-7, "1.0e-7"),
        (2.5e20, "2.5e+20"),
        (std::f64::consts::PI / 50.0, "0.06283185307179587"),
    ] {
        assert_eq!(ros_double(value), text);
        assert_eq!(text.parse::<f64>().ok(), Some(value));
    }
}

#[test]
fn the_machine_as_a_parameters_file() {
    let machine = machine();
    let project = project(&format!(
        "{NODE}[deploy.names]\nmaxDist = \"kick.max_dist\"\nkickTimeout = \"kick.timeout\"\n"
    ));
    let deploy = project.deploy.as_ref().expect("a deploy section");
    let text = ros2_file(&machine, &deploy.node, &deploy.names);
    expect![[r#"
        attacker:
          ros__parameters:
            aimMargin: 0.06283185307179587
            kick:
              max_dist: 80.0
              timeout: 2.0
    "#]]
    .assert_eq(&text);
    // It reads back: every parameter bound, none drifting.
    let file = ParamsFile::parse(Path::new("config/attacker.yaml"), text);
    let binding = bind(&project, &machine, &file).expect("binds");
    assert_eq!(binding.bound.len(), 3);
    assert!(binding.drifts(&machine).is_empty());
    // A wildcard node is quoted only where YAML needs it.
    expect![[r#"
        /**:
          ros__parameters:
            aimMargin: 0.06283185307179587
            maxDist: 80.0
            kickTimeout: 2.0
    "#]]
    .assert_eq(&ros2_file(&machine, "/**", &[]));
}

/// `[deploy]` errors, as `srtr.toml:LINE:COL: message`.
fn check_section(deploy: &str, expect: Expect) {
    let text = format!("machine = \"attacker.rsm\"\n{deploy}");
    match project::parse(Path::new("srtr.toml"), &text) {
        Ok(project) => panic!("expected an error, got {:?}", project.deploy),
        Err(error) => expect.assert_eq(&format!("{error}\n")),
    }
}

#[test]
fn the_deploy_section_is_read_with_spans() {
    let project = project(&format!(
        "{NODE}[deploy.names]\nmaxDist = \"kick.max_dist\"\n"
    ));
    let deploy = project.deploy.as_ref().expect("a deploy section");
    let at = |span: Span| &project.source[span.range()];
    assert_eq!(deploy.file, Path::new("config/attacker.yaml"));
    assert_eq!(at(deploy.file_span), "\"config/attacker.yaml\"");
    assert_eq!(deploy.node, "attacker");
    assert_eq!(at(deploy.node_span), "\"attacker\"");
    assert_eq!(at(deploy.span), "[deploy]");
    let [name] = deploy.names.as_slice() else {
        panic!("one name: {:?}", deploy.names);
    };
    assert_eq!(
        (at(name.param_span), at(name.ros_span)),
        ("maxDist", "\"kick.max_dist\"")
    );
    assert_eq!(deploy.ros_name("maxDist"), "kick.max_dist");
    assert_eq!(deploy.ros_name("aimMargin"), "aimMargin");
    let inline = project::parse(
        Path::new("/p/srtr.toml"),
        "machine = \"m.rsm\"\ndeploy = { file = \"a.yaml\", node = \"/**\" }\n",
    )
    .expect("parses");
    let deploy = inline.deploy.expect("a deploy section");
    assert_eq!(deploy.file, Path::new("/p/a.yaml"));
    assert!(deploy.names.is_empty());
}

#[test]
fn deploy_section_errors() {
    check_section(
        "[deploy]\nfile = \"a.yaml\"\nnode = \"attacker\"\nnodes = 1\n",
        expect![[r#"
            srtr.toml:5:1: unknown key `nodes` in `[deploy]`; expected one of `file`, `node`, `names`
        "#]],
    );
    check_section(
        "[deploy]\nnode = \"attacker\"\n",
        expect![[r#"
            srtr.toml:2:1: missing key `file` in `[deploy]`, the path of the ROS 2 parameters file
        "#]],
    );
    check_section(
        "[deploy]\nfile = \"a.yaml\"\n",
        expect![[r#"
            srtr.toml:2:1: missing key `node` in `[deploy]`, the node's name in the parameters file
        "#]],
    );
    check_section(
        "[deploy]\nfile = 3\nnode = \"attacker\"\n",
        expect![[r#"
            srtr.toml:3:8: `file` of `[deploy]` must be a string (the path of the ROS 2 parameters file), found 3
        "#]],
    );
    check_section(
        "[deploy]\nfile = \"a.yaml\"\nnode = \"my node\"\n",
        expect![[r#"
            srtr.toml:4:8: `node` of `[deploy]` must be a ROS 2 node name (`attacker`, `/ns/attacker`, or `/**`), found "my node"
        "#]],
    );
    check_section(
        "deploy = \"a.yaml\"\n",
        expect![[r#"
            srtr.toml:2:10: `deploy` must be a table, found "a.yaml"
        "#]],
    );
    check_section(
        "[deploy]\nfile = \"a.yaml\"\nnode = \"a\"\n[deploy.names]\nmaxDist = 3\n",
        expect![[r#"
            srtr.toml:6:11: `maxDist` in `[deploy.names]` must be a string (a dotted ROS parameter name), found 3
        "#]],
    );
    check_section(
        "[deploy]\nfile = \"a.yaml\"\nnode = \"a\"\n[deploy.names]\nmaxDist = \"kick..max\"\n",
        expect![[r#"
            srtr.toml:6:11: `maxDist` in `[deploy.names]` must be a dotted ROS parameter name (`kick.max_dist`), found "kick..max"
        "#]],
    );
    check_section(
        "[deploy]\nfile = \"a.yaml\"\nnode = \"a\"\n[deploy.names]\na = \"x.y\"\nb = \"x.y\"\n",
        expect![[r#"
            srtr.toml:7:5: `b` and `a` both name the ROS parameter `x.y`
        "#]],
    );
}
