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
          rankdir=LR;
          node [shape=box, style=rounded];
          __start [shape=point, label=""];
          START [label="START"];
          GOTO [label="GOTO"];
          KICK [label="KICK"];
          END [label="END", peripheries=2];
          __start -> START;
          START -> GOTO;
          GOTO -> KICK [label="aimErr < aimMargin && norm(relLoc) < ma…", tooltip="aimErr < aimMargin && norm(relLoc) < maxDist && abs(relLocY) < maxYLoc && time > lastKick + kickTimeout"];
          GOTO -> GOTO [label="otherwise", tooltip="!(aimErr < aimMargin && norm(relLoc) < maxDist && abs(relLocY) < maxYLoc && time > lastKick + kickTimeout)"];
          KICK -> END [label="timeInKick > kickTimeout", tooltip="timeInKick > kickTimeout"];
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
            direction LR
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
          rankdir=LR;
          node [shape=box, style=rounded];
          __start [shape=point, label=""];
          Start [label="Start"];
          GoTo [label="GoTo"];
          Intercept [label="Intercept"];
          Catch [label="Catch"];
          Kick [label="Kick"];
          End [label="End", peripheries=2];
          __start -> Start;
          Start -> GoTo [label="ballSpeed < stillSpeed", tooltip="ballSpeed < stillSpeed"];
          Start -> Catch [label="approaching", tooltip="!(ballSpeed < stillSpeed) && approaching"];
          Start -> Intercept [label="otherwise", tooltip="!(ballSpeed < stillSpeed) && !(approaching)"];
          GoTo -> Kick [label="dist < kickDist && aimErr < aimMargin &…", tooltip="dist < kickDist && aimErr < aimMargin && abs(lateral) < kickWidth && abs(robotTurnRate) < maxTurnRate"];
          GoTo -> Catch [label="!hasBall && ballSpeed > movingSpeed &&…", tooltip="!(dist < kickDist && aimErr < aimMargin && abs(lateral) < kickWidth && abs(robotTurnRate) < maxTurnRate) && !hasBall && ballSpeed > movingSpeed && approaching"];
          GoTo -> Intercept [label="!hasBall && ballSpeed > movingSpeed", tooltip="!(dist < kickDist && aimErr < aimMargin && abs(lateral) < kickWidth && abs(robotTurnRate) < maxTurnRate) && !hasBall && ballSpeed > movingSpeed && !(approaching)"];
          GoTo -> GoTo [label="otherwise", tooltip="!(dist < kickDist && aimErr < aimMargin && abs(lateral) < kickWidth && abs(robotTurnRate) < maxTurnRate) && !(!hasBall && ballSpeed > movingSpeed)"];
          Intercept -> Kick [label="dist < interceptKickDist && aimErr < in…", tooltip="dist < interceptKickDist && aimErr < interceptAimMargin && abs(lateral) < kickWidth && relSpeed < maxRelSpeed"];
          Intercept -> GoTo [label="hasBall || ballSpeed < stillSpeed", tooltip="!(dist < interceptKickDist && aimErr < interceptAimMargin && abs(lateral) < kickWidth && relSpeed < maxRelSpeed) && (hasBall || ballSpeed < stillSpeed)"];
          Intercept -> Catch [label="approaching", tooltip="!(dist < interceptKickDist && aimErr < interceptAimMargin && abs(lateral) < kickWidth && relSpeed < maxRelSpeed) && !(hasBall || ballSpeed < stillSpeed) && approaching"];
          Intercept -> Intercept [label="otherwise", tooltip="!(dist < interceptKickDist && aimErr < interceptAimMargin && abs(lateral) < kickWidth && relSpeed < maxRelSpeed) && !(hasBall || ballSpeed < stillSpeed) && !(approaching)"];
          Catch -> Kick [label="dist < catchDist && aimErr < catchAimMa…", tooltip="dist < catchDist && aimErr < catchAimMargin && abs(lateral) < kickWidth"];
          Catch -> GoTo [label="hasBall || ballSpeed < stillSpeed", tooltip="!(dist < catchDist && aimErr < catchAimMargin && abs(lateral) < kickWidth) && (hasBall || ballSpeed < stillSpeed)"];
          Catch -> Intercept [label="!approaching && ballSpeed > movingSpeed", tooltip="!(dist < catchDist && aimErr < catchAimMargin && abs(lateral) < kickWidth) && !(hasBall || ballSpeed < stillSpeed) && !approaching && ballSpeed > movingSpeed"];
          Catch -> Catch [label="otherwise", tooltip="!(dist < catchDist && aimErr < catchAimMargin && abs(lateral) < kickWidth) && !(hasBall || ballSpeed < stillSpeed) && !(!approaching && ballSpeed > movingSpeed)"];
          Kick -> End [label="kicked || timeInKick > kickTimeout", tooltip="kicked || timeInKick > kickTimeout"];
          Kick -> Kick [label="otherwise", tooltip="!(kicked || timeInKick > kickTimeout)"];
        }
    "#]],
    );
    check_dot(
        DEFLECTOR,
        expect![[r#"
        digraph Deflector {
          rankdir=LR;
          node [shape=box, style=rounded];
          __start [shape=point, label=""];
          Setup [label="Setup"];
          Wait [label="Wait"];
          Kick [label="Kick"];
          End [label="End", peripheries=2];
          __start -> Setup;
          Setup -> Wait [label="dist(robotLoc, receiveLoc) < setupDist…", tooltip="dist(robotLoc, receiveLoc) < setupDist && abs(angle_mod(robotAng - receiveAng)) < setupAim"];
          Setup -> Setup [label="otherwise", tooltip="!(dist(robotLoc, receiveLoc) < setupDist && abs(angle_mod(robotAng - receiveAng)) < setupAim)"];
          Wait -> Kick [label="closing > minClosingSpeed && gap < clos…", tooltip="closing > minClosingSpeed && gap < closing * kickLeadTime"];
          Wait -> Wait [label="otherwise", tooltip="!(closing > minClosingSpeed && gap < closing * kickLeadTime)"];
          Kick -> End [label="kicked || timeInKick > kickTimeout", tooltip="kicked || timeInKick > kickTimeout"];
          Kick -> Kick [label="otherwise", tooltip="!(kicked || timeInKick > kickTimeout)"];
        }
    "#]],
    );
    check_dot(
        DOCKER,
        expect![[r#"
        digraph Docker {
          rankdir=LR;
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
          Start -> S1Forward [label="abs(e1) < startAlign", tooltip="abs(e1) < startAlign"];
          Start -> S1Left [label="e1 > 0", tooltip="!(abs(e1) < startAlign) && e1 > 0"];
          Start -> S1Right [label="otherwise", tooltip="!(abs(e1) < startAlign) && !(e1 > 0)"];
          S1Left -> S2Left [label="norm(toWaypoint) < stage2Dist && e2 > s…", tooltip="norm(toWaypoint) < stage2Dist && e2 > s2Align"];
          S1Forward -> S2Left [label="norm(toWaypoint) < stage2Dist && e2 > s…", tooltip="norm(toWaypoint) < stage2Dist && e2 > s2Align"];
          S1Right -> S2Left [label="norm(toWaypoint) < stage2Dist && e2 > s…", tooltip="norm(toWaypoint) < stage2Dist && e2 > s2Align"];
          S1Left -> S2Right [label="norm(toWaypoint) < stage2Dist && e2 < -…", tooltip="norm(toWaypoint) < stage2Dist && !(e2 > s2Align) && e2 < -s2Align"];
          S1Forward -> S2Right [label="norm(toWaypoint) < stage2Dist && e2 < -…", tooltip="norm(toWaypoint) < stage2Dist && !(e2 > s2Align) && e2 < -s2Align"];
          S1Right -> S2Right [label="norm(toWaypoint) < stage2Dist && e2 < -…", tooltip="norm(toWaypoint) < stage2Dist && !(e2 > s2Align) && e2 < -s2Align"];
          S1Left -> S2Forward [label="norm(toWaypoint) < stage2Dist", tooltip="norm(toWaypoint) < stage2Dist && !(e2 > s2Align) && !(e2 < -s2Align)"];
          S1Forward -> S2Forward [label="norm(toWaypoint) < stage2Dist", tooltip="norm(toWaypoint) < stage2Dist && !(e2 > s2Align) && !(e2 < -s2Align)"];
          S1Right -> S2Forward [label="norm(toWaypoint) < stage2Dist", tooltip="norm(toWaypoint) < stage2Dist && !(e2 > s2Align) && !(e2 < -s2Align)"];
          S1Forward -> S1Left [label="e1 > s1Drift", tooltip="!(norm(toWaypoint) < stage2Dist) && e1 > s1Drift"];
          S1Forward -> S1Right [label="e1 < -s1Drift", tooltip="!(norm(toWaypoint) < stage2Dist) && !(e1 > s1Drift) && e1 < -s1Drift"];
          S1Forward -> S1Forward [label="otherwise", tooltip="!(norm(toWaypoint) < stage2Dist) && !(e1 > s1Drift) && !(e1 < -s1Drift)"];
          S1Left -> S1Forward [label="abs(e1) < s1Align", tooltip="!(norm(toWaypoint) < stage2Dist) && abs(e1) < s1Align"];
          S1Right -> S1Forward [label="abs(e1) < s1Align", tooltip="!(norm(toWaypoint) < stage2Dist) && abs(e1) < s1Align"];
          S1Left -> S1Left [label="e1 > 0", tooltip="!(norm(toWaypoint) < stage2Dist) && !(abs(e1) < s1Align) && e1 > 0"];
          S1Right -> S1Left [label="e1 > 0", tooltip="!(norm(toWaypoint) < stage2Dist) && !(abs(e1) < s1Align) && e1 > 0"];
          S1Left -> S1Right [label="otherwise", tooltip="!(norm(toWaypoint) < stage2Dist) && !(abs(e1) < s1Align) && !(e1 > 0)"];
          S1Right -> S1Right [label="otherwise", tooltip="!(norm(toWaypoint) < stage2Dist) && !(abs(e1) < s1Align) && !(e1 > 0)"];
          S2Left -> End [label="along < dockDist", tooltip="along < dockDist"];
          S2Forward -> End [label="along < dockDist", tooltip="along < dockDist"];
          S2Right -> End [label="along < dockDist", tooltip="along < dockDist"];
          S2Forward -> S2Left [label="e2 > s2Drift", tooltip="!(along < dockDist) && e2 > s2Drift"];
          S2Forward -> S2Right [label="e2 < -s2Drift", tooltip="!(along < dockDist) && !(e2 > s2Drift) && e2 < -s2Drift"];
          S2Forward -> S2Forward [label="otherwise", tooltip="!(along < dockDist) && !(e2 > s2Drift) && !(e2 < -s2Drift)"];
          S2Left -> S2Forward [label="abs(e2) < s2Align", tooltip="!(along < dockDist) && abs(e2) < s2Align"];
          S2Right -> S2Forward [label="abs(e2) < s2Align", tooltip="!(along < dockDist) && abs(e2) < s2Align"];
          S2Left -> S2Left [label="e2 > 0", tooltip="!(along < dockDist) && !(abs(e2) < s2Align) && e2 > 0"];
          S2Right -> S2Left [label="e2 > 0", tooltip="!(along < dockDist) && !(abs(e2) < s2Align) && e2 > 0"];
          S2Left -> S2Right [label="otherwise", tooltip="!(along < dockDist) && !(abs(e2) < s2Align) && !(e2 > 0)"];
          S2Right -> S2Right [label="otherwise", tooltip="!(along < dockDist) && !(abs(e2) < s2Align) && !(e2 > 0)"];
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
            direction LR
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
            direction LR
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
            direction LR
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
            direction LR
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
          rankdir=LR;
          node [shape=box, style=rounded];
          __start [shape=point, label=""];
          START [label="START\n1 visit", penwidth=2];
          GOTO [label="GOTO\n3 visits", penwidth=2];
          KICK [label="KICK\n1 visit", penwidth=2];
          END [label="END", peripheries=2];
          __start -> START;
          START -> GOTO [label="×1", penwidth=2, color=blue];
          GOTO -> KICK [label="aimErr < aimMargin && norm(relLoc) < ma… ×1", penwidth=2, color=blue, tooltip="aimErr < aimMargin && norm(relLoc) < maxDist && abs(relLocY) < maxYLoc && time > lastKick + kickTimeout"];
          GOTO -> GOTO [label="otherwise ×2", penwidth=2, color=blue, tooltip="!(aimErr < aimMargin && norm(relLoc) < maxDist && abs(relLocY) < maxYLoc && time > lastKick + kickTimeout)"];
          KICK -> END [label="timeInKick > kickTimeout", tooltip="timeInKick > kickTimeout"];
          GOTO -> KICK [label="✗ t=5: expect KICK", style=dashed, color=red];
        }
    "#]].assert_eq(&graph.to_dot());
    let svg = graph.to_svg().expect("lays out");
    assert!(svg.contains("✗ t=5: expect KICK"), "{svg}");
}

/// The canvas is cropped to the drawing: every box and every point of
/// every edge lies inside the view box, and fig3's four states in a row
/// (layout-rs alone gives it a canvas hundreds of units tall) get a strip.
#[test]
fn the_svg_canvas_fits_the_drawing() {
    for source in [FIG3, ATTACKER, DEFLECTOR, DOCKER] {
        let svg = graph_of(source).to_svg().expect("lays out");
        let document = roxmltree::Document::parse(&svg).expect("well-formed XML");
        let view: Vec<f64> = document
            .root_element()
            .attribute("viewBox")
            .expect("a view box")
            .split(' ')
            .map(|n| n.parse().expect("a number"))
            .collect();
        let inside = |x: f64, y: f64| {
            x >= view[0] && y >= view[1] && x <= view[0] + view[2] && y <= view[1] + view[3]
        };
        for node in document.descendants() {
            let at = |name: &str| node.attribute(name).and_then(|v| v.parse::<f64>().ok());
            if node.has_tag_name("rect")
                && let (Some(x), Some(y), Some(w), Some(h)) =
                    (at("x"), at("y"), at("width"), at("height"))
            {
                assert!(
                    inside(x, y) && inside(x + w, y + h),
                    "a box outside:\n{svg}"
                );
            }
            if node.has_tag_name("path") {
                for (x, y) in svg::path_points(node.attribute("d").unwrap_or("")) {
                    assert!(inside(x, y), "an edge outside:\n{svg}");
                }
            }
        }
        if source == FIG3 {
            assert!(view[3] < 200.0, "fig3 is {} units tall:\n{svg}", view[3]);
        }
    }
}

/// Every state of every sample is a box in the SVG, with its name, and
/// the SVG is well-formed XML.
#[test]
fn the_svg_has_every_state() {
    for source in [FIG3, ATTACKER, DEFLECTOR, DOCKER] {
        let graph = graph_of(source);
        let svg = graph.to_svg().expect("lays out");
        let document = roxmltree::Document::parse(&svg).expect("well-formed XML");
        for state in &graph.states {
            let group = document
                .descendants()
                .find(|n| n.attribute("data-state") == Some(state.name.as_str()));
            assert!(group.is_some(), "{} has no shape:\n{svg}", state.name);
            let named = document
                .descendants()
                .any(|n| n.is_text() && n.text().is_some_and(|t| t.trim().ends_with(&state.name)));
            assert!(named, "{} has no label:\n{svg}", state.name);
        }
    }
}
