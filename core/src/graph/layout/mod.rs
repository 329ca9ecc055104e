//! A layered (Sugiyama-style) layout, top to bottom, for the state graph's
//! SVG ([`super::svg`]), as a pipeline of one module per stage: the cycles
//! broken ([`cycles`]), the nodes put in layers with the start first and the
//! final states last ([`layers`]), each layer ordered to cross few edges
//! ([`order`]), every box given its place ([`coords`]), and the edges drawn
//! as cubic Béziers through the places of their dummy nodes ([`route`]).
//!
//! Every edge spans at least two layers, and its label is a box in the
//! middle one, laid out like a node beside its edge's line: so no label
//! overlaps a node or another label, and each sits on its own edge. A
//! self-loop is a small lobe on the right of its node, reaching to its label
//! (a node's loops' labels stand in a column), and the node's box is
//! counted that much wider.
//!
//! Each stage costs time linear in the layered graph (nodes, edges and the
//! dummy nodes of long edges), times a log for sorting and a fixed number of
//! sweeps; an edge has at most [`LONG_EDGE`] dummies, so the layered graph
//! is linear in the graph. The layout knows sizes, not text: what the boxes hold and how
//! they are drawn is the SVG writer's.

mod coords;
mod cycles;
mod layers;
mod order;
mod route;

/// The width and height of a box, in SVG units.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Size {
    pub width: f64,
    pub height: f64,
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Point {
    pub x: f64,
    pub y: f64,
}

/// What is laid out: boxes, and edges between them with a label box each
/// (of no size when the edge has no label).
pub(super) struct Graph {
    pub nodes: Vec<Size>,
    pub edges: Vec<EdgeSpec>,
    /// The node drawn first (the start state).
    pub first: Option<usize>,
    /// The nodes drawn last where nothing leaves them (the final states).
    pub last: Vec<usize>,
}

pub(super) struct EdgeSpec {
    pub from: usize,
    pub to: usize,
    pub label: Size,
}

/// Where everything went.
pub(super) struct Layout {
    /// The centre of each node.
    pub nodes: Vec<Point>,
    /// Each edge of [`Graph::edges`], in its order.
    pub edges: Vec<Route>,
    pub width: f64,
    pub height: f64,
}

/// An edge's line, from its source's border to its target's, and its
/// label's place.
pub(super) struct Route {
    pub start: Point,
    /// Cubic segments: two control points and the end of each.
    pub curves: Vec<[Point; 3]>,
    /// The top left corner of the label's box.
    pub label: Point,
}

/// Room around the drawing.
pub(super) const MARGIN: f64 = 16.0;

/// Lays `graph` out.
pub(super) fn lay_out(graph: &Graph) -> Layout {
    let reversed = cycles::reversed_edges(graph);
    let ranks = layers::ranks(graph, &reversed);
    let mut layered = Layered::new(graph, &reversed, &ranks);
    order::reduce_crossings(&mut layered);
    coords::assign(&mut layered);
    route::routes(graph, &layered)
}

/// The layered graph the stages after layering share: nodes and the dummy
/// nodes of long edges, each in a layer, joined only between neighbouring
/// layers.
struct Layered {
    items: Vec<Item>,
    /// The items of each layer, left to right.
    layers: Vec<Vec<usize>>,
    /// For each edge of the graph, how it runs through the layers.
    chains: Vec<Chain>,
}

/// A box in a layer: a node, or a point of a long edge (carrying the
/// edge's label, or nothing).
struct Item {
    /// The graph's node, for a node.
    node: Option<usize>,
    /// How far the box reaches left and right of its `x`.
    left: f64,
    right: f64,
    height: f64,
    layer: usize,
    /// The item's index in its layer.
    position: usize,
    x: f64,
    y: f64,
    /// The items joined to it in the layer above and in the layer below.
    up: Vec<usize>,
    down: Vec<usize>,
}

/// An edge as the layers see it.
enum Chain {
    /// From its upper end down to its lower end, through its dummy items;
    /// `reversed` when the edge itself points up.
    Down {
        items: Vec<usize>,
        reversed: bool,
        label: usize,
    },
    /// A self-loop: the `index`th of its node's.
    Loop { node: usize, index: usize },
}

/// A self-loop reaches this far right of its node.
const LOOP_REACH: f64 = 18.0;
/// An edge across more layers than this is a long edge (see
/// [`Layered::new`]): the paper's machines have none.
const LONG_EDGE: usize = 16;
/// The gap between a line and its label.
const LABEL_GAP: f64 = 5.0;

impl Layered {
    fn new(graph: &Graph, reversed: &[bool], ranks: &[usize]) -> Layered {
        let layer_count = ranks.iter().map(|r| 2 * r + 1).max().unwrap_or(0);
        let mut layered = Layered {
            items: Vec::new(),
            layers: vec![Vec::new(); layer_count],
            chains: Vec::with_capacity(graph.edges.len()),
        };
        // The loops of each node widen its box by the loops and their
        // labels, stacked in a column on its right.
        let mut loops: Vec<Vec<Size>> = vec![Vec::new(); graph.nodes.len()];
        for edge in graph.edges.iter().filter(|e| e.from == e.to) {
            if let Some(list) = loops.get_mut(edge.from) {
                list.push(edge.label);
            }
        }
        for (node, size) in graph.nodes.iter().enumerate() {
            let labels = &loops[node];
            let mut right = size.width / 2.0;
            let mut height = size.height;
            if !labels.is_empty() {
                let widest = labels.iter().map(|l| l.width).fold(0.0, f64::max);
                right += LOOP_REACH + LABEL_GAP + widest;
                height = height.max(labels.iter().map(|l| l.height).sum());
            }
            layered.push(Item {
                node: Some(node),
                left: size.width / 2.0,
                right,
                height,
                layer: 2 * ranks[node],
                ..Item::default()
            });
        }
        let mut loop_counts = vec![0; graph.nodes.len()];
        for (edge, spec) in graph.edges.iter().enumerate() {
            if spec.from == spec.to {
                let index = loop_counts[spec.from];
                loop_counts[spec.from] += 1;
                layered.chains.push(Chain::Loop {
                    node: spec.from,
                    index,
                });
                continue;
            }
            let (upper, lower) = if reversed[edge] {
                (spec.to, spec.from)
            } else {
                (spec.from, spec.to)
            };
            let (top, bottom) = (2 * ranks[upper], 2 * ranks[lower]);
            // The label goes in the odd layer in the middle of the edge; a
            // long edge has only a dummy below its upper end (the label's)
            // and one above its lower end, and crosses the layers between
            // in one curve, so that a graph of many layers does not get a
            // dummy for every layer every edge crosses.
            let long = bottom - top > LONG_EDGE;
            let label_layer = if long {
                top + 1
            } else {
                top + 1 + 2 * (((bottom - top) / 2 - 1) / 2)
            };
            let through: Vec<usize> = if long {
                vec![top + 1, bottom - 1]
            } else {
                (top + 1..bottom).collect()
            };
            let mut items = vec![upper];
            let mut label = upper;
            for layer in through {
                let has_label = layer == label_layer;
                let id = layered.push(Item {
                    node: None,
                    left: 1.0,
                    right: if has_label && spec.label.width > 0.0 {
                        LABEL_GAP + spec.label.width
                    } else {
                        1.0
                    },
                    height: if has_label { spec.label.height } else { 0.0 },
                    layer,
                    ..Item::default()
                });
                if has_label {
                    label = id;
                }
                items.push(id);
            }
            items.push(lower);
            for pair in items.windows(2) {
                layered.items[pair[0]].down.push(pair[1]);
                layered.items[pair[1]].up.push(pair[0]);
            }
            layered.chains.push(Chain::Down {
                items,
                reversed: reversed[edge],
                label,
            });
        }
        layered
    }

    fn push(&mut self, mut item: Item) -> usize {
        let id = self.items.len();
        item.position = self.layers[item.layer].len();
        self.layers[item.layer].push(id);
        self.items.push(item);
        id
    }

    /// Sets each item's `position` from `layers`.
    fn number(&mut self) {
        for layer in &self.layers {
            for (position, id) in layer.iter().enumerate() {
                self.items[*id].position = position;
            }
        }
    }
}

impl Default for Item {
    fn default() -> Item {
        Item {
            node: None,
            left: 0.0,
            right: 0.0,
            height: 0.0,
            layer: 0,
            position: 0,
            x: 0.0,
            y: 0.0,
            up: Vec::new(),
            down: Vec::new(),
        }
    }
}
