//! A trace's timeline (SPEC §8 `srtr.timeline`, `srtr repair --plot`):
//! the state the machine returns at each timestep, with the current
//! parameters and, after a repair, with the repaired ones; the timesteps
//! whose outcome the repair changes highlighted, and the corrections marked
//! ✓ where they hold and ✗ where they do not. Drawn as SVG by hand: a strip
//! chart (one row per state, one column per timestep) needs no layout.
//!
//! Each column is a `<g class="srtr-step" data-t="T">`, for an editor to
//! select the timestep on a click. Its colours are classes in the picture's
//! own `<style>`, from the theme's CSS variables (as the state graph's).

use std::collections::HashMap;
use std::fmt::Write as _;

use crate::eval;
use crate::graph::TracePathError;
use crate::machine::{Machine, StateId};
use crate::session::Session;

/// The most columns drawn: past it, evenly spaced timesteps are kept, and
/// every corrected or changed one.
pub const MAX_COLUMNS: usize = 2000;

#[derive(Clone, Debug, PartialEq)]
pub struct Timeline {
    pub trace: String,
    pub states: Vec<String>,
    /// The columns, in order of `t`.
    pub steps: Vec<Step>,
    /// The trace's elements; more than `steps.len()` when sampled.
    pub elements: usize,
    /// Whether `after` is a repair's outcome.
    pub repaired: bool,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    pub t: u64,
    pub recorded: StateId,
    /// The next state with the current parameters; `None` where the machine
    /// fails on the element.
    pub before: Option<StateId>,
    /// With the repaired parameters (equal to `before` without a repair).
    pub after: Option<StateId>,
    /// The state a correction here expects.
    pub expected: Option<StateId>,
}

impl Step {
    pub fn changed(&self) -> bool {
        self.before != self.after
    }
}

/// The timeline of trace `name`: each element evaluated with `old`, and
/// with `new` when there is a repair. Walks the trace through its reader.
pub fn timeline(
    machine: &Machine,
    session: &Session,
    name: &str,
    old: &[f64],
    new: Option<&[f64]>,
) -> Result<Timeline, TracePathError> {
    crate::graph::known_trace(session, name)?;
    let expected: HashMap<u64, StateId> = session
        .corrections(machine)
        .into_iter()
        .filter(|c| c.trace == name)
        .filter_map(|c| Some((c.t, c.expected.state()?)))
        .collect();
    let mut steps = Vec::new();
    session
        .walk(name, &mut |element| {
            let Ok(env) = eval::bind(machine, element) else {
                return Ok(());
            };
            let before = eval::next_state(machine, old, &env).ok();
            let after = match new {
                Some(new) => eval::next_state(machine, new, &env).ok(),
                None => before,
            };
            steps.push(Step {
                t: element.t,
                recorded: env.state,
                before,
                after,
                expected: expected.get(&element.t).copied(),
            });
            Ok(())
        })
        .map_err(TracePathError::Trace)?;
    let elements = steps.len();
    if steps.len() > MAX_COLUMNS {
        let every = steps.len().div_ceil(MAX_COLUMNS);
        let mut i = 0;
        steps.retain(|s| {
            let keep = i % every == 0 || s.changed() || s.expected.is_some();
            i += 1;
            keep
        });
    }
    Ok(Timeline {
        trace: name.to_owned(),
        states: machine.states.iter().map(|s| s.name.clone()).collect(),
        steps,
        elements,
        repaired: new.is_some(),
    })
}

/// The colours, from the CSS variables a VS Code webview sets from its
/// theme; each is preceded by its fallback alone, for renderers that do
/// not read `var()`.
const STYLE: &str = "\
.srtr-timeline { color: #1f2328; color: var(--vscode-editor-foreground, #1f2328); }
.srtr-timeline text { fill: currentColor; }
.srtr-timeline .srtr-background { fill: #ffffff; fill: var(--vscode-editor-background, #ffffff); }
.srtr-timeline .srtr-row { stroke: currentColor; stroke-opacity: 0.15; }
.srtr-timeline .srtr-recorded { fill: none; stroke: currentColor; stroke-opacity: 0.35; }
.srtr-timeline .srtr-changed { fill: rgba(212, 167, 44, 0.3); }
.srtr-timeline .srtr-now { fill: #1f6feb; fill: var(--vscode-charts-blue, #1f6feb); }
.srtr-timeline .srtr-before { fill: currentColor; fill-opacity: 0.45; }
.srtr-timeline .srtr-after { fill: none; stroke: #1f6feb; stroke: var(--vscode-charts-blue, #1f6feb); stroke-width: 2; }
.srtr-timeline .srtr-holds { fill: #1a7f37; fill: var(--vscode-charts-green, #1a7f37); }
.srtr-timeline .srtr-fails { fill: #cf222e; fill: var(--vscode-errorForeground, #cf222e); }
.srtr-timeline .srtr-muted { fill-opacity: 0.7; }
";

const ROW: f64 = 26.0;
const LEFT: f64 = 110.0;
const TOP: f64 = 48.0;

impl Timeline {
    /// The timesteps whose outcome the repair changes.
    pub fn changed(&self) -> impl Iterator<Item = u64> + '_ {
        self.steps.iter().filter(|s| s.changed()).map(|s| s.t)
    }

    /// The timeline as one SVG document.
    pub fn to_svg(&self) -> String {
        let body = self.svg_body(0.0);
        let (width, height) = self.size();
        format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"srtr-timeline\" width=\"{width:.0}\" height=\"{height:.0}\" \
             viewBox=\"0 0 {width:.0} {height:.0}\" font-family=\"sans-serif\" font-size=\"12\">\n\
             <style>\n{STYLE}</style>\n<rect class=\"srtr-background\" width=\"100%\" height=\"100%\"/>\n{body}</svg>\n"
        )
    }

    /// Several timelines, one below the other, in one SVG document.
    pub fn stack_svg(timelines: &[Timeline]) -> String {
        let mut body = String::new();
        let mut y = 0.0;
        let mut width: f64 = 300.0;
        for timeline in timelines {
            body.push_str(&timeline.svg_body(y));
            let (w, h) = timeline.size();
            width = width.max(w);
            y += h;
        }
        format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"srtr-timeline\" width=\"{width:.0}\" height=\"{y:.0}\" \
             viewBox=\"0 0 {width:.0} {y:.0}\" font-family=\"sans-serif\" font-size=\"12\">\n\
             <style>\n{STYLE}</style>\n<rect class=\"srtr-background\" width=\"100%\" height=\"100%\"/>\n{body}</svg>\n"
        )
    }

    fn column_width(&self) -> f64 {
        (1200.0 / self.steps.len().max(1) as f64).clamp(3.0, 28.0)
    }

    fn size(&self) -> (f64, f64) {
        let width = LEFT + self.column_width() * self.steps.len() as f64 + 40.0;
        let height = TOP + ROW * self.states.len() as f64 + 64.0;
        (width.max(900.0), height)
    }

    fn svg_body(&self, y0: f64) -> String {
        let mut out = String::new();
        let w = self.column_width();
        let rows = self.states.len() as f64;
        let row_y = |state: StateId| y0 + TOP + ROW * (state.index() as f64 + 0.5);
        let changed = self.steps.iter().filter(|s| s.changed()).count();
        let held = |s: &Step, outcome: Option<StateId>| s.expected.map(|e| outcome == Some(e));
        let holding = self
            .steps
            .iter()
            .filter(|s| held(s, s.after) == Some(true))
            .count();
        let corrections = self.steps.iter().filter(|s| s.expected.is_some()).count();
        let mut title = format!(
            "{}: {} timesteps, {} of {} corrections hold",
            escape(&self.trace),
            self.elements,
            holding,
            corrections
        );
        if self.repaired {
            let _ = write!(title, " after the repair, which changes {changed} outcomes");
        }
        if self.steps.len() < self.elements {
            let _ = write!(title, " ({} columns shown)", self.steps.len());
        }
        let _ = writeln!(
            out,
            "<text x=\"8\" y=\"{:.1}\" font-size=\"14\" font-weight=\"bold\">{title}</text>",
            y0 + 20.0
        );
        for (i, state) in self.states.iter().enumerate() {
            let y = y0 + TOP + ROW * (i as f64 + 0.5);
            let _ = writeln!(
                out,
                "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\" dominant-baseline=\"middle\" class=\"srtr-state\" data-state=\"{}\">{}</text>\n\
                 <line x1=\"{LEFT:.1}\" y1=\"{y:.1}\" x2=\"{:.1}\" y2=\"{y:.1}\" class=\"srtr-row\"/>",
                LEFT - 8.0,
                y,
                escape(state),
                escape(state),
                LEFT + w * self.steps.len() as f64
            );
        }
        // The recorded state, as a thin line through the rows.
        let mut points = String::new();
        for (i, step) in self.steps.iter().enumerate() {
            let _ = write!(
                points,
                "{:.1},{:.1} ",
                LEFT + w * (i as f64 + 0.5),
                row_y(step.recorded)
            );
        }
        let _ = writeln!(
            out,
            "<polyline class=\"srtr-recorded\" points=\"{}\"/>",
            points.trim_end()
        );
        let radius = (w / 3.0).clamp(1.5, 5.0);
        for (i, step) in self.steps.iter().enumerate() {
            let x = LEFT + w * i as f64;
            let cx = x + w / 2.0;
            let _ = write!(
                out,
                "<g class=\"srtr-step{}\" data-t=\"{}\"><title>t={}: recorded {}",
                if step.changed() { " changed" } else { "" },
                step.t,
                step.t,
                escape(self.name(step.recorded))
            );
            let _ = write!(out, ", returns {}", escape(self.outcome(step.before)));
            if self.repaired {
                let _ = write!(
                    out,
                    ", after the repair {}",
                    escape(self.outcome(step.after))
                );
            }
            if let Some(expected) = step.expected {
                let _ = write!(out, ", expected {}", escape(self.name(expected)));
            }
            let _ = write!(
                out,
                "</title><rect x=\"{x:.1}\" y=\"{:.1}\" width=\"{w:.1}\" height=\"{:.1}\"{}/>",
                y0 + TOP,
                ROW * rows,
                // The webview's hover and selection fill the others.
                if step.changed() {
                    " class=\"srtr-changed\""
                } else {
                    " fill=\"transparent\""
                }
            );
            if let Some(before) = step.before {
                let class = if self.repaired {
                    "srtr-before"
                } else {
                    "srtr-now"
                };
                let _ = write!(
                    out,
                    "<circle class=\"{class}\" cx=\"{cx:.1}\" cy=\"{:.1}\" r=\"{radius:.1}\"/>",
                    row_y(before)
                );
            }
            if self.repaired
                && let Some(after) = step.after
            {
                let _ = write!(
                    out,
                    "<circle class=\"srtr-after\" cx=\"{cx:.1}\" cy=\"{:.1}\" r=\"{:.1}\"/>",
                    row_y(after),
                    radius + 1.5
                );
            }
            if let Some(expected) = step.expected {
                let holds = held(step, step.after) == Some(true);
                let _ = write!(
                    out,
                    "<text x=\"{cx:.1}\" y=\"{:.1}\" text-anchor=\"middle\" dominant-baseline=\"middle\" font-size=\"16\" font-weight=\"bold\" class=\"{}\">{}</text>",
                    // Above the dots of the row.
                    row_y(expected) - ROW * 0.5,
                    if holds { "srtr-holds" } else { "srtr-fails" },
                    if holds { "✓" } else { "✗" }
                );
            }
            out.push_str("</g>\n");
        }
        // The t axis: the first and last timesteps, and the corrected ones.
        let axis_y = y0 + TOP + ROW * rows + 16.0;
        let last = self.steps.len().saturating_sub(1);
        for (i, step) in self.steps.iter().enumerate() {
            if i == 0 || i == last || step.expected.is_some() {
                let _ = writeln!(
                    out,
                    "<text x=\"{:.1}\" y=\"{axis_y:.1}\" text-anchor=\"middle\" class=\"srtr-muted\">t={}</text>",
                    LEFT + w * (i as f64 + 0.5),
                    step.t
                );
            }
        }
        let legend = if self.repaired {
            "● returns now   ○ returns after the repair   ▮ changed by the repair   ✓/✗ correction holds / not   — recorded"
        } else {
            "● returns now   ✓/✗ correction holds / not   — recorded"
        };
        let _ = writeln!(
            out,
            "<text x=\"8\" y=\"{:.1}\" class=\"srtr-muted\">{legend}</text>",
            axis_y + 22.0
        );
        out
    }

    fn name(&self, state: StateId) -> &str {
        self.states.get(state.index()).map_or("?", String::as_str)
    }

    fn outcome(&self, state: Option<StateId>) -> &str {
        state.map_or("(an error)", |s| self.name(s))
    }
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::analyze;

    #[test]
    fn fig3_before_and_after_a_repair() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../samples/fig3");
        let opened = crate::session::open(&root.join("srtr.toml")).expect("opens");
        let analysis = analyze(&opened.source);
        let machine = analysis.runnable().expect("valid");
        let old: Vec<f64> = machine.params.iter().map(|p| p.value).collect();
        let mut new = old.clone();
        let max_dist = machine
            .params
            .iter()
            .position(|p| p.name == "maxDist")
            .expect("maxDist");
        new[max_dist] = 80.01;
        let timeline =
            timeline(machine, &opened.session, "run1", &old, Some(&new)).expect("the sample");
        assert_eq!(timeline.elements, 9);
        // As `srtr repair samples/fig3` reports: the corrected t=5, and
        // t=6, t=7, t=8 besides.
        assert_eq!(timeline.changed().collect::<Vec<_>>(), [5, 6, 7, 8]);
        let step = &timeline.steps[5];
        assert_eq!(
            (step.before, step.after, step.expected),
            (
                machine.state_named("GOTO"),
                machine.state_named("KICK"),
                machine.state_named("KICK")
            )
        );
        let svg = timeline.to_svg();
        let document = roxmltree::Document::parse(&svg).expect("well-formed XML");
        let columns: Vec<&str> = document
            .descendants()
            .filter_map(|n| n.attribute("data-t"))
            .collect();
        assert_eq!(columns, ["0", "1", "2", "3", "4", "5", "6", "7", "8"]);
        assert!(svg.contains("1 of 1 corrections hold after the repair, which changes 4 outcomes"));
        assert!(svg.contains(">✓</text>"), "{svg}");
        // Before the repair, the correction is violated.
        let now = super::timeline(machine, &opened.session, "run1", &old, None).expect("sample");
        assert!(now.to_svg().contains(">✗</text>"));
        assert_eq!(now.changed().count(), 0);
        let unknown = super::timeline(machine, &opened.session, "run9", &old, None);
        assert!(matches!(unknown, Err(TracePathError::Unknown { .. })));
        // The theme's colours, nothing written in black or white: the
        // body names classes, the style the variables.
        for svg in [svg, now.to_svg()] {
            let (style, body) = svg.split_once("</style>").expect("a style");
            for colour in ["black", "white", "fill=\"#", "stroke=\"#"] {
                assert!(!body.contains(colour), "{colour} in\n{body}");
            }
            assert!(
                style.contains("var(--vscode-editor-foreground, #"),
                "{style}"
            );
            assert!(
                style.contains("var(--vscode-editor-background, #"),
                "{style}"
            );
        }
    }
}
