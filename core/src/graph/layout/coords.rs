//! Coordinate assignment. Each layer's `y` follows from the tallest box in
//! it. Each item's `x` starts packed to the left, then sweeps down and up
//! move every layer, keeping its order and the gaps between its boxes, as
//! close as it can (in least squares) to where its neighbours in the layer
//! just swept pull it: an isotonic regression, solved exactly in linear
//! time by pooling adjacent violators. The pull of a long edge's dummies on
//! each other is the strongest, so long edges run straight (the weights of
//! Graphviz `dot`'s network-simplex placement, without the simplex).

use super::{Layered, MARGIN};

/// Sweeps, alternately down and up, then one pulled from both sides.
const SWEEPS: usize = 8;
/// The gap between two nodes side by side, and between any other boxes.
const NODE_GAP: f64 = 28.0;
const GAP: f64 = 12.0;
/// The space between layers.
const LAYER_GAP: f64 = 24.0;
/// Room above the top layer for the start's arrow.
pub(super) const TOP: f64 = MARGIN + 22.0;

pub(super) fn assign(layered: &mut Layered) {
    let mut top = TOP;
    for layer in &layered.layers {
        let height = layer
            .iter()
            .map(|id| layered.items[*id].height)
            .fold(0.0, f64::max);
        for &id in layer {
            layered.items[id].y = top + height / 2.0;
        }
        top += height + LAYER_GAP;
    }
    for index in 0..layered.layers.len() {
        let mut x = 0.0;
        let mut previous: Option<usize> = None;
        for &id in &layered.layers[index] {
            if let Some(previous) = previous {
                x += separation(layered, previous, id);
            }
            layered.items[id].x = x;
            previous = Some(id);
        }
    }
    let count = layered.layers.len();
    for sweep in 0..=SWEEPS {
        let sides = match sweep {
            s if s == SWEEPS => Pull::Both,
            s if s % 2 == 0 => Pull::Up,
            _ => Pull::Down,
        };
        let order: Vec<usize> = match sides {
            Pull::Down => (0..count).rev().collect(),
            _ => (0..count).collect(),
        };
        for layer in order {
            place(layered, layer, sides);
        }
    }
    let left = layered
        .items
        .iter()
        .map(|i| i.x - i.left)
        .fold(f64::INFINITY, f64::min);
    if left.is_finite() {
        for item in &mut layered.items {
            item.x += MARGIN - left;
        }
    }
}

#[derive(Clone, Copy)]
enum Pull {
    Up,
    Down,
    Both,
}

/// The least distance between the centres of `left` and `right`, side by
/// side in a layer.
fn separation(layered: &Layered, left: usize, right: usize) -> f64 {
    let (a, b) = (&layered.items[left], &layered.items[right]);
    let gap = if a.node.is_some() && b.node.is_some() {
        NODE_GAP
    } else {
        GAP
    };
    a.right + gap + b.left
}

/// How strongly the items at the ends of an edge segment pull each other.
fn weight(layered: &Layered, a: usize, b: usize) -> f64 {
    match (layered.items[a].node, layered.items[b].node) {
        (None, None) => 8.0,
        (None, _) | (_, None) => 2.0,
        _ => 1.0,
    }
}

/// Moves `layer` to its neighbours' pull, keeping its order and gaps.
fn place(layered: &mut Layered, layer: usize, pull: Pull) {
    let ids = &layered.layers[layer];
    let mut targets = Vec::with_capacity(ids.len());
    let mut weights = Vec::with_capacity(ids.len());
    let mut offsets = Vec::with_capacity(ids.len());
    let mut offset = 0.0;
    for (position, &id) in ids.iter().enumerate() {
        if position > 0 {
            offset += separation(layered, ids[position - 1], id);
        }
        let item = &layered.items[id];
        let neighbours: Box<dyn Iterator<Item = &usize>> = match pull {
            Pull::Up => Box::new(item.up.iter()),
            Pull::Down => Box::new(item.down.iter()),
            Pull::Both => Box::new(item.up.iter().chain(&item.down)),
        };
        let (mut sum, mut total) = (0.0, 0.0);
        for &n in neighbours {
            let w = weight(layered, id, n);
            sum += w * layered.items[n].x;
            total += w;
        }
        // An item nothing pulls stays where it is, if it can.
        let (target, w) = if total > 0.0 {
            (sum / total, total)
        } else {
            (item.x, 0.01)
        };
        targets.push(target - offset);
        weights.push(w);
        offsets.push(offset);
    }
    // Pool adjacent violators: blocks of (weight, weighted sum, length).
    let mut blocks: Vec<(f64, f64, usize)> = Vec::new();
    for (target, w) in targets.iter().zip(&weights) {
        blocks.push((*w, w * target, 1));
        while blocks.len() > 1 {
            let (w2, s2, n2) = blocks[blocks.len() - 1];
            let (w1, s1, n1) = blocks[blocks.len() - 2];
            if s1 / w1 <= s2 / w2 {
                break;
            }
            blocks.pop();
            let last = blocks.len() - 1;
            blocks[last] = (w1 + w2, s1 + s2, n1 + n2);
        }
    }
    let mut position = 0;
    for (w, s, n) in blocks {
        for _ in 0..n {
            let id = layered.layers[layer][position];
            layered.items[id].x = s / w + offsets[position];
            position += 1;
        }
    }
}
