use expect_test::{Expect, expect};

use super::*;
use crate::check::analyze;

fn graph_of(source: &str) -> StateGraph {
    let analysis = analyze(source);
    let machine = analysis.runnable().expect("the sample is valid");
    state_graph(machine, source)
}

fn check_dot(source: &str, expected: Expect) {
    expected.assert_eq(&graph_of(source).to_dot());
}

fn check_mermaid(source: &str, expected: Expect) {
    expected.assert_eq(&graph_of(source).to_mermaid());
}

const FIG3: &str = include_str!("../../../samples/fig3/attacker.rsm");
const ATTACKER: &str = include_str!("../../../samples/attacker/attacker.rsm");
const DEFLECTOR: &str = include_str!("../../../samples/deflector/deflector.rsm");
const DOCKER: &str = include_str!("../../../samples/docker/docker.rsm");

#[test]
fn fig3_dot() {
    check_dot(
        FIG3,
        expect![[r#"
        digraph Attacker {
          node [shape=box, style=rounded];
          __start [shape=point, label=""];
          START [label="START"];
          GOTO [label="GOTO"];
          KICK [label="KICK"];
          END [label="END", peripheries=2];
          __start -> START;
          START -> GOTO;
          GOTO -> KICK [label="aimErr < aimMargin && norm(relLoc) < ma…", tooltip="aimErr < aimMargin && norm(relLoc) < maxDist && abs(relLocY) < maxYLoc && time > lastKick + kickTimeout"];
          GOTO -> GOTO [label="otherwise"];
          KICK -> END [label="timeInKick > kickTimeout"];
        }
    "#]],
    );
}

#[test]
fn fig3_mermaid() {
    check_mermaid(
        FIG3,
        expect![[r#"
        stateDiagram-v2
            direction TB
            [*] --> START
            START --> GOTO
            GOTO --> KICK : aimErr < aimMargin && norm(relLoc) < ma…
            GOTO --> GOTO : otherwise
            KICK --> END : timeInKick > kickTimeout
            END --> [*]
    "#]],
    );
}

#[test]
fn the_papers_machines_dot() {
    check_dot(
        ATTACKER,
        expect![[r#"
        digraph Attacker {
          node [shape=box, style=rounded];
          __start [shape=point, label=""];
          Start [label="Start"];
          GoTo [label="GoTo"];
          Intercept [label="Intercept"];
          Catch [label="Catch"];
          Kick [label="Kick"];
          End [label="End", peripheries=2];
          __start -> Start;
          Start -> GoTo [label="ballSpeed < stillSpeed"];
          Start -> Catch [label="approaching"];
          Start -> Intercept [label="otherwise"];
          GoTo -> Kick [label="dist < kickDist && aimErr < aimMargin &…", tooltip="dist < kickDist && aimErr < aimMargin && abs(lateral) < kickWidth && abs(robotTurnRate) < maxTurnRate"];
          GoTo -> Catch [label="!hasBall && ballSpeed > movingSpeed &&…", tooltip="!hasBall && ballSpeed > movingSpeed && approaching"];
          GoTo -> Intercept [label="!hasBall && ballSpeed > movingSpeed"];
          GoTo -> GoTo [label="otherwise"];
          Intercept -> Kick [label="dist < interceptKickDist && aimErr < in…", tooltip="dist < interceptKickDist && aimErr < interceptAimMargin && abs(lateral) < kickWidth && relSpeed < maxRelSpeed"];
          Intercept -> GoTo [label="hasBall || ballSpeed < stillSpeed"];
          Intercept -> Catch [label="approaching"];
          Intercept -> Intercept [label="otherwise"];
          Catch -> Kick [label="dist < catchDist && aimErr < catchAimMa…", tooltip="dist < catchDist && aimErr < catchAimMargin && abs(lateral) < kickWidth"];
          Catch -> GoTo [label="hasBall || ballSpeed < stillSpeed"];
          Catch -> Intercept [label="!approaching && ballSpeed > movingSpeed"];
          Catch -> Catch [label="otherwise"];
          Kick -> End [label="kicked || timeInKick > kickTimeout"];
          Kick -> Kick [label="otherwise"];
        }
    "#]],
    );
    check_dot(
        DEFLECTOR,
        expect![[r#"
        digraph Deflector {
          node [shape=box, style=rounded];
          __start [shape=point, label=""];
          Setup [label="Setup"];
          Wait [label="Wait"];
          Kick [label="Kick"];
          End [label="End", peripheries=2];
          __start -> Setup;
          Setup -> Wait [label="dist(robotLoc, receiveLoc) < setupDist…", tooltip="dist(robotLoc, receiveLoc) < setupDist && abs(angle_mod(robotAng - receiveAng)) < setupAim"];
          Setup -> Setup [label="otherwise"];
          Wait -> Kick [label="closing > minClosingSpeed && gap < clos…", tooltip="closing > minClosingSpeed && gap < closing * kickLeadTime"];
          Wait -> Wait [label="otherwise"];
          Kick -> End [label="kicked || timeInKick > kickTimeout"];
          Kick -> Kick [label="otherwise"];
        }
    "#]],
    );
    check_dot(
        DOCKER,
        expect![[r#"
        digraph Docker {
          node [shape=box, style=rounded];
          __start [shape=point, label=""];
          Start [label="Start"];
          S1Left [label="S1Left"];
          S1Forward [label="S1Forward"];
          S1Right [label="S1Right"];
          S2Left [label="S2Left"];
          S2Forward [label="S2Forward"];
          S2Right [label="S2Right"];
          End [label="End", peripheries=2];
          __start -> Start;
          Start -> S1Forward [label="abs(e1) < startAlign"];
          Start -> S1Left [label="e1 > 0"];
          Start -> S1Right [label="otherwise"];
          S1Left -> S2Left [label="norm(toWaypoint) < stage2Dist && e2 > s…", tooltip="norm(toWaypoint) < stage2Dist && e2 > s2Align"];
          S1Forward -> S2Left [label="norm(toWaypoint) < stage2Dist && e2 > s…", tooltip="norm(toWaypoint) < stage2Dist && e2 > s2Align"];
          S1Right -> S2Left [label="norm(toWaypoint) < stage2Dist && e2 > s…", tooltip="norm(toWaypoint) < stage2Dist && e2 > s2Align"];
          S1Left -> S2Right [label="norm(toWaypoint) < stage2Dist && e2 < -…", tooltip="norm(toWaypoint) < stage2Dist && e2 < -s2Align"];
          S1Forward -> S2Right [label="norm(toWaypoint) < stage2Dist && e2 < -…", tooltip="norm(toWaypoint) < stage2Dist && e2 < -s2Align"];
          S1Right -> S2Right [label="norm(toWaypoint) < stage2Dist && e2 < -…", tooltip="norm(toWaypoint) < stage2Dist && e2 < -s2Align"];
          S1Left -> S2Forward [label="norm(toWaypoint) < stage2Dist"];
          S1Forward -> S2Forward [label="norm(toWaypoint) < stage2Dist"];
          S1Right -> S2Forward [label="norm(toWaypoint) < stage2Dist"];
          S1Forward -> S1Left [label="e1 > s1Drift"];
          S1Forward -> S1Right [label="e1 < -s1Drift"];
          S1Forward -> S1Forward [label="otherwise"];
          S1Left -> S1Forward [label="abs(e1) < s1Align"];
          S1Right -> S1Forward [label="abs(e1) < s1Align"];
          S1Left -> S1Left [label="e1 > 0"];
          S1Right -> S1Left [label="e1 > 0"];
          S1Left -> S1Right [label="otherwise"];
          S1Right -> S1Right [label="otherwise"];
          S2Left -> End [label="along < dockDist"];
          S2Forward -> End [label="along < dockDist"];
          S2Right -> End [label="along < dockDist"];
          S2Forward -> S2Left [label="e2 > s2Drift"];
          S2Forward -> S2Right [label="e2 < -s2Drift"];
          S2Forward -> S2Forward [label="otherwise"];
          S2Left -> S2Forward [label="abs(e2) < s2Align"];
          S2Right -> S2Forward [label="abs(e2) < s2Align"];
          S2Left -> S2Left [label="e2 > 0"];
          S2Right -> S2Left [label="e2 > 0"];
          S2Left -> S2Right [label="otherwise"];
          S2Right -> S2Right [label="otherwise"];
        }
    "#]],
    );
}

#[test]
fn the_papers_machines_mermaid() {
    check_mermaid(
        ATTACKER,
        expect![[r#"
        stateDiagram-v2
            direction TB
            [*] --> Start
            Start --> GoTo : ballSpeed < stillSpeed
            Start --> Catch : approaching
            Start --> Intercept : otherwise
            GoTo --> Kick : dist < kickDist && aimErr < aimMargin &…
            GoTo --> Catch : !hasBall && ballSpeed > movingSpeed &&…
            GoTo --> Intercept : !hasBall && ballSpeed > movingSpeed
            GoTo --> GoTo : otherwise
            Intercept --> Kick : dist < interceptKickDist && aimErr < in…
            Intercept --> GoTo : hasBall || ballSpeed < stillSpeed
            Intercept --> Catch : approaching
            Intercept --> Intercept : otherwise
            Catch --> Kick : dist < catchDist && aimErr < catchAimMa…
            Catch --> GoTo : hasBall || ballSpeed < stillSpeed
            Catch --> Intercept : !approaching && ballSpeed > movingSpeed
            Catch --> Catch : otherwise
            Kick --> End : kicked || timeInKick > kickTimeout
            Kick --> Kick : otherwise
            End --> [*]
    "#]],
    );
    check_mermaid(
        DEFLECTOR,
        expect![[r#"
        stateDiagram-v2
            direction TB
            [*] --> Setup
            Setup --> Wait : dist(robotLoc, receiveLoc) < setupDist…
            Setup --> Setup : otherwise
            Wait --> Kick : closing > minClosingSpeed && gap < clos…
            Wait --> Wait : otherwise
            Kick --> End : kicked || timeInKick > kickTimeout
            Kick --> Kick : otherwise
            End --> [*]
    "#]],
    );
    check_mermaid(
        DOCKER,
        expect![[r#"
        stateDiagram-v2
            direction TB
            [*] --> Start
            Start --> S1Forward : abs(e1) < startAlign
            Start --> S1Left : e1 > 0
            Start --> S1Right : otherwise
            S1Left --> S2Left : norm(toWaypoint) < stage2Dist && e2 > s…
            S1Forward --> S2Left : norm(toWaypoint) < stage2Dist && e2 > s…
            S1Right --> S2Left : norm(toWaypoint) < stage2Dist && e2 > s…
            S1Left --> S2Right : norm(toWaypoint) < stage2Dist && e2 < -…
            S1Forward --> S2Right : norm(toWaypoint) < stage2Dist && e2 < -…
            S1Right --> S2Right : norm(toWaypoint) < stage2Dist && e2 < -…
            S1Left --> S2Forward : norm(toWaypoint) < stage2Dist
            S1Forward --> S2Forward : norm(toWaypoint) < stage2Dist
            S1Right --> S2Forward : norm(toWaypoint) < stage2Dist
            S1Forward --> S1Left : e1 > s1Drift
            S1Forward --> S1Right : e1 < -s1Drift
            S1Forward --> S1Forward : otherwise
            S1Left --> S1Forward : abs(e1) < s1Align
            S1Right --> S1Forward : abs(e1) < s1Align
            S1Left --> S1Left : e1 > 0
            S1Right --> S1Left : e1 > 0
            S1Left --> S1Right : otherwise
            S1Right --> S1Right : otherwise
            S2Left --> End : along < dockDist
            S2Forward --> End : along < dockDist
            S2Right --> End : along < dockDist
            S2Forward --> S2Left : e2 > s2Drift
            S2Forward --> S2Right : e2 < -s2Drift
            S2Forward --> S2Forward : otherwise
            S2Left --> S2Forward : abs(e2) < s2Align
            S2Right --> S2Forward : abs(e2) < s2Align
            S2Left --> S2Left : e2 > 0
            S2Right --> S2Left : e2 > 0
            S2Left --> S2Right : otherwise
            S2Right --> S2Right : otherwise
            End --> [*]
    "#]],
    );
}

#[test]
fn unreachable_states_are_flagged_and_self_loops_drawn() {
    let source = "machine M {\n  states A, B, C, D;\n  final C;\n  input go: bool;\n  transition {\n    if (state == A && go) { return B; }\n    if (state == B) { return B; }\n    if (state == D) { return C; }\n  }\n}\n";
    let graph = graph_of(source);
    let flags: Vec<(&str, bool)> = graph
        .states
        .iter()
        .map(|s| (s.name.as_str(), s.unreachable))
        .collect();
    assert_eq!(
        flags,
        [("A", false), ("B", false), ("C", true), ("D", true)]
    );
    let edges: Vec<(u32, u32, Option<&str>)> = graph
        .edges
        .iter()
        .map(|e| (e.from.0, e.to.0, e.condition.as_deref()))
        .collect();
    assert_eq!(edges, [(0, 1, Some("go")), (1, 1, None), (3, 2, None)]);
    check_mermaid(
        source,
        expect![[r#"
        stateDiagram-v2
            direction TB
            C: C (unreachable)
            D: D (unreachable)
            [*] --> A
            A --> B : go
            B --> B
            D --> C
            C --> [*]
            class C unreachable
            class D unreachable
            classDef unreachable stroke-dasharray: 5 5, color: gray
    "#]],
    );
}

#[test]
fn a_trace_and_its_corrections_drawn_over_the_graph() {
    let analysis = analyze(FIG3);
    let machine = analysis.runnable().expect("valid");
    let id = |name: &str| machine.state_named(name).expect("a state");
    let recorded = [id("START"), id("GOTO"), id("GOTO"), id("GOTO"), id("KICK")];
    let graph = state_graph(machine, FIG3).with_trace(
        "run1",
        &recorded,
        vec![CorrectionMark {
            t: 5,
            from: id("GOTO"),
            expected: id("KICK"),
            holds: Some(false),
        }],
    );
    expect![[r#"
        digraph Attacker {
          node [shape=box, style=rounded];
          __start [shape=point, label=""];
          START [label="START\n1 visit", penwidth=2];
          GOTO [label="GOTO\n3 visits", penwidth=2];
          KICK [label="KICK\n1 visit", penwidth=2];
          END [label="END", peripheries=2];
          __start -> START;
          START -> GOTO [label="×1", penwidth=2, color=blue];
          GOTO -> KICK [label="aimErr < aimMargin && norm(relLoc) < ma… ×1", penwidth=2, color=blue, tooltip="aimErr < aimMargin && norm(relLoc) < maxDist && abs(relLocY) < maxYLoc && time > lastKick + kickTimeout"];
          GOTO -> GOTO [label="otherwise ×2", penwidth=2, color=blue];
          KICK -> END [label="timeInKick > kickTimeout"];
          GOTO -> KICK [label="✗ t=5: expect KICK", style=dashed, color=red];
        }
    "#]].assert_eq(&graph.to_dot());
    let svg = graph.to_svg();
    assert!(svg.contains("✗ t=5: expect KICK"), "{svg}");
}

/// An else-if chain's labels are each branch's own condition and the last
/// one `otherwise`, never the negations of the branches before it, so the
/// DOT grows linearly with the chain.
#[test]
fn an_else_if_chain_labels_each_branch_by_its_own_condition() {
    let chain = |branches: usize| {
        let mut text =
            String::from("machine M {\n  states Idle, Go;\n  input x: num;\n  transition {\n    ");
        for i in 0..branches {
            text += &format!("if (x < {i}) {{ return Go; }} else ");
        }
        text += "{ return Idle; }\n  }\n}\n";
        text
    };
    let dot = graph_of(&chain(3)).to_dot();
    expect![[r#"
        digraph M {
          node [shape=box, style=rounded];
          __start [shape=point, label=""];
          Idle [label="Idle"];
          Go [label="Go"];
          __start -> Idle;
          Idle -> Go [label="x < 0"];
          Go -> Go [label="x < 0"];
          Idle -> Go [label="x < 1"];
          Go -> Go [label="x < 1"];
          Idle -> Go [label="x < 2"];
          Go -> Go [label="x < 2"];
          Idle -> Idle [label="otherwise"];
          Go -> Idle [label="otherwise"];
        }
    "#]]
    .assert_eq(&dot);
    let (short, long) = (graph_of(&chain(100)), graph_of(&chain(200)));
    for graph in [&short, &long] {
        for text in [graph.to_dot(), graph.to_mermaid(), graph.to_svg()] {
            assert!(!text.contains("!("), "a negation in a label:\n{text}");
        }
    }
    let ratio = long.to_dot().len() as f64 / short.to_dot().len() as f64;
    assert!(ratio < 2.2, "the DOT grows {ratio}× for twice the branches");
}
