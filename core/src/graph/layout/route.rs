//! Edge routing: each edge's line as cubic Béziers through the places its
//! dummy items were given, leaving each point vertically so the curve is
//! smooth there and runs straight past its label; the edges at a node's
//! top or bottom spread along it in the order of where they go, so they do
//! not cross as they leave. A self-loop bulges out of its node's right side
//! and its label stands beside it. Linear in the layered graph.

use super::{Chain, Graph, LABEL_GAP, LOOP_REACH, Layered, Layout, MARGIN, Point, Route};

/// The most room between two edges at a node's border.
const PORT_STEP: f64 = 10.0;

pub(super) fn routes(graph: &Graph, layered: &Layered) -> Layout {
    let ports = Ports::new(graph, layered);
    let mut loops: Vec<Vec<usize>> = vec![Vec::new(); graph.nodes.len()];
    for (edge, spec) in graph.edges.iter().enumerate() {
        if spec.from == spec.to {
            loops[spec.from].push(edge);
        }
    }
    let centre = |node: usize| {
        let item = &layered.items[node];
        Point {
            x: item.x,
            y: item.y,
        }
    };
    let edges = layered
        .chains
        .iter()
        .enumerate()
        .map(|(edge, chain)| match chain {
            Chain::Down {
                items,
                reversed,
                label,
            } => {
                let mut points: Vec<Point> = Vec::with_capacity(items.len());
                for (step, &id) in items.iter().enumerate() {
                    let item = &layered.items[id];
                    let point = match item.node {
                        Some(node) if step == 0 => Point {
                            x: item.x + ports.below[edge],
                            y: item.y + graph.nodes[node].height / 2.0,
                        },
                        Some(node) => Point {
                            x: item.x + ports.above[edge],
                            y: item.y - graph.nodes[node].height / 2.0,
                        },
                        None => Point {
                            x: item.x,
                            y: item.y,
                        },
                    };
                    points.push(point);
                }
                // The label's point, where the line runs vertically.
                let mut at_label = items.iter().position(|id| id == label);
                if *reversed {
                    points.reverse();
                    at_label = at_label.map(|i| items.len() - 1 - i);
                }
                let label = &layered.items[*label];
                Route {
                    start: points[0],
                    curves: curves(&points, at_label),
                    label: Point {
                        x: label.x + LABEL_GAP,
                        y: label.y - label.height / 2.0,
                    },
                }
            }
            Chain::Loop { node, index } => {
                let c = centre(*node);
                let size = graph.nodes[*node];
                let right = c.x + size.width / 2.0;
                // The node's loops' labels stand in a column centred on it;
                // each loop's lobe reaches to the middle of its own.
                let own = &loops[*node];
                let height = |e: &usize| graph.edges[*e].label.height;
                let top = c.y - own.iter().map(height).sum::<f64>() / 2.0;
                let above: f64 = own[..*index].iter().map(height).sum();
                let level = top + above + height(&own[*index]) / 2.0;
                let room = (size.height / 2.0 - 6.0).max(0.0);
                let attach = c.y + (level - c.y).clamp(-room, room);
                // A cubic with both control points at `right + pull` reaches
                // three quarters of the way to them.
                let pull = LOOP_REACH / 0.75;
                Route {
                    start: Point {
                        x: right,
                        y: attach - 4.0,
                    },
                    curves: vec![[
                        Point {
                            x: right + pull,
                            y: level - 8.0,
                        },
                        Point {
                            x: right + pull,
                            y: level + 8.0,
                        },
                        Point {
                            x: right,
                            y: attach + 4.0,
                        },
                    ]],
                    label: Point {
                        x: right + LOOP_REACH + LABEL_GAP,
                        y: top + above,
                    },
                }
            }
        })
        .collect();
    let width = layered
        .items
        .iter()
        .map(|i| i.x + i.right)
        .fold(0.0, f64::max)
        + MARGIN;
    let height = layered
        .items
        .iter()
        .map(|i| i.y + i.height / 2.0)
        .fold(0.0, f64::max)
        + MARGIN;
    Layout {
        nodes: (0..graph.nodes.len()).map(centre).collect(),
        edges,
        width,
        height,
    }
}

/// Cubic Béziers through `points`: vertical at both ends and at
/// `vertical`, elsewhere along the line from the point before to the point
/// after (Catmull-Rom), so that a long edge bends once, not at every layer.
fn curves(points: &[Point], vertical: Option<usize>) -> Vec<[Point; 3]> {
    let last = points.len() - 1;
    // The control point after (`sign` 1) or before (-1) point `i`, towards
    // neighbour `j`.
    let control = |i: usize, j: usize, sign: f64| {
        let (p, q) = (points[i], points[j]);
        if i == 0 || i == last || Some(i) == vertical {
            Point {
                x: p.x,
                y: p.y + (q.y - p.y) / 2.0,
            }
        } else {
            let (before, after) = (points[i - 1], points[i + 1]);
            Point {
                x: p.x + sign * (after.x - before.x) / 6.0,
                y: p.y + sign * (after.y - before.y) / 6.0,
            }
        }
    };
    (0..last)
        .map(|i| {
            [
                control(i, i + 1, 1.0),
                control(i + 1, i, -1.0),
                points[i + 1],
            ]
        })
        .collect()
}

/// Where each edge meets its nodes, as an offset from the node's centre
/// along its bottom (`below`, at the upper end) and its top (`above`, at
/// the lower end).
struct Ports {
    below: Vec<f64>,
    above: Vec<f64>,
}

impl Ports {
    fn new(graph: &Graph, layered: &Layered) -> Ports {
        let count = graph.nodes.len();
        let mut leaving: Vec<Vec<(f64, usize)>> = vec![Vec::new(); count];
        let mut arriving: Vec<Vec<(f64, usize)>> = vec![Vec::new(); count];
        for (edge, chain) in layered.chains.iter().enumerate() {
            if let Chain::Down { items, .. } = chain {
                let (upper, lower) = (items[0], items[items.len() - 1]);
                let next = layered.items[items[1]].x;
                let before = layered.items[items[items.len() - 2]].x;
                leaving[upper].push((next, edge));
                arriving[lower].push((before, edge));
            }
        }
        let mut ports = Ports {
            below: vec![0.0; layered.chains.len()],
            above: vec![0.0; layered.chains.len()],
        };
        for node in 0..count {
            let width = graph.nodes[node].width;
            spread(&mut leaving[node], width, &mut ports.below);
            spread(&mut arriving[node], width, &mut ports.above);
        }
        ports
    }
}

/// Spreads the edges `at` one border of a node `width` wide, in the order
/// of the `x` they head for, centred on the node.
fn spread(at: &mut [(f64, usize)], width: f64, offsets: &mut [f64]) {
    if at.len() < 2 {
        return;
    }
    at.sort_by(|a, b| a.0.total_cmp(&b.0));
    let step = PORT_STEP.min((width - 12.0).max(0.0) / (at.len() - 1) as f64);
    let middle = (at.len() - 1) as f64 / 2.0;
    for (k, (_, edge)) in at.iter().enumerate() {
        offsets[*edge] = (k as f64 - middle) * step;
    }
}
