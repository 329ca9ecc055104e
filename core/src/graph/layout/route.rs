//! Edge routing: each edge's line as cubic Béziers through the places its
//! dummy items were given, straight down through each layer (past its
//! label, between the boxes beside it) and bending only between layers; the edges at a node's
//! top or bottom spread along it in the order of where they go, so they do
//! not cross as they leave. A self-loop bulges out of its node's right side
//! and its label stands beside it. Linear in the layered graph.

use super::{Chain, Graph, LABEL_GAP, LOOP_REACH, Layered, Layout, MARGIN, Point, Route};

/// The most room between two edges at a node's border.
const PORT_STEP: f64 = 10.0;

pub(super) fn routes(graph: &Graph, layered: &Layered) -> Layout {
    let ports = Ports::new(graph, layered);
    let half_heights: Vec<f64> = layered
        .layers
        .iter()
        .map(|layer| {
            layer
                .iter()
                .map(|id| layered.items[*id].height / 2.0)
                .fold(0.0, f64::max)
        })
        .collect();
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
                        // Straight down through its layer, so that it bends
                        // only between layers, clear of boxes and labels.
                        None => {
                            let half = half_heights[item.layer];
                            if half > 0.0 {
                                points.push(Point {
                                    x: item.x,
                                    y: item.y - half,
                                });
                            }
                            Point {
                                x: item.x,
                                y: item.y + half,
                            }
                        }
                    };
                    points.push(point);
                }
                if *reversed {
                    points.reverse();
                }
                let label = &layered.items[*label];
                Route {
                    start: points[0],
                    curves: curves(&points),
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

/// Cubic Béziers through `points`, leaving and reaching each vertically:
/// straight where two points are one above the other, an S between layers.
fn curves(points: &[Point]) -> Vec<[Point; 3]> {
    points
        .windows(2)
        .map(|pair| {
            let (p, q) = (pair[0], pair[1]);
            let half = (q.y - p.y) / 2.0;
            [
                Point {
                    x: p.x,
                    y: p.y + half,
                },
                Point {
                    x: q.x,
                    y: q.y - half,
                },
                q,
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
