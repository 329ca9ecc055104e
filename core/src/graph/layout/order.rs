//! Crossing reduction: the order of the items in each layer. A depth-first
//! walk down from the top layer gives a first order that keeps each node's
//! branches together; then sweeps down and up sort each layer by the
//! barycentre of its neighbours in the layer just swept, and the order with
//! the fewest crossings, counted exactly, is kept. A fixed number of
//! sweeps, each a sort per layer: n log n in the layered graph.

use super::Layered;

/// Sweeps tried after the first order (alternately down and up).
const SWEEPS: usize = 8;

pub(super) fn reduce_crossings(layered: &mut Layered) {
    first_order(layered);
    let mut best = layered.layers.clone();
    let mut fewest = crossings(layered);
    for sweep in 0..SWEEPS {
        if fewest == 0 {
            break;
        }
        let count = layered.layers.len();
        if sweep % 2 == 0 {
            for layer in 1..count {
                sort_layer(layered, layer, Side::Up);
            }
        } else {
            for layer in (0..count.saturating_sub(1)).rev() {
                sort_layer(layered, layer, Side::Down);
            }
        }
        let now = crossings(layered);
        if now < fewest {
            fewest = now;
            best = layered.layers.clone();
        }
    }
    layered.layers = best;
    layered.number();
}

#[derive(Clone, Copy)]
enum Side {
    Up,
    Down,
}

/// Each layer in the order a depth-first walk down from the items of the
/// layers, top first, meets its items.
fn first_order(layered: &mut Layered) {
    let mut seen = vec![false; layered.items.len()];
    let mut layers: Vec<Vec<usize>> = vec![Vec::new(); layered.layers.len()];
    let mut stack = Vec::new();
    for layer in &layered.layers {
        for &root in layer {
            if seen[root] {
                continue;
            }
            seen[root] = true;
            stack.push(root);
            while let Some(item) = stack.pop() {
                layers[layered.items[item].layer].push(item);
                // Reversed, so that the first edge is walked first.
                for &next in layered.items[item].down.iter().rev() {
                    if !seen[next] {
                        seen[next] = true;
                        stack.push(next);
                    }
                }
            }
        }
    }
    layered.layers = layers;
    layered.number();
}

/// Sorts `layer` by the mean position of each item's neighbours on `side`;
/// an item with none keeps its place (as a fraction of the layer).
fn sort_layer(layered: &mut Layered, layer: usize, side: Side) {
    let own = layered.layers[layer].len().max(1) as f64;
    let other = match side {
        Side::Up => layer.checked_sub(1),
        Side::Down => Some(layer + 1),
    }
    .and_then(|l| layered.layers.get(l))
    .map_or(1, Vec::len)
    .max(1) as f64;
    let mut keyed: Vec<(f64, usize)> = layered.layers[layer]
        .iter()
        .map(|&id| {
            let item = &layered.items[id];
            let neighbours = match side {
                Side::Up => &item.up,
                Side::Down => &item.down,
            };
            let key = if neighbours.is_empty() {
                item.position as f64 * other / own
            } else {
                neighbours
                    .iter()
                    .map(|n| layered.items[*n].position as f64)
                    .sum::<f64>()
                    / neighbours.len() as f64
            };
            (key, id)
        })
        .collect();
    keyed.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (position, (_, id)) in keyed.iter().enumerate() {
        layered.layers[layer][position] = *id;
        layered.items[*id].position = position;
    }
}

/// The crossings of the edges between each pair of neighbouring layers:
/// the inversions of the lower ends when the edges are sorted by their
/// upper ends, counted with a Fenwick tree.
fn crossings(layered: &Layered) -> u64 {
    let mut total = 0;
    let mut pairs: Vec<(usize, usize)> = Vec::new();
    for (index, layer) in layered.layers.iter().enumerate() {
        let Some(lower) = layered.layers.get(index + 1) else {
            break;
        };
        pairs.clear();
        for &id in layer {
            let item = &layered.items[id];
            // A long edge's two dummies are joined across layers; the
            // curve between them is not counted.
            for &next in &item.down {
                if layered.items[next].layer == index + 1 {
                    pairs.push((item.position, layered.items[next].position));
                }
            }
        }
        pairs.sort_unstable();
        let mut tree = vec![0u64; lower.len() + 1];
        for (seen, &(_, position)) in pairs.iter().enumerate() {
            // Edges already counted whose lower end is right of this one.
            let mut at_or_left = 0;
            let mut i = position + 1;
            while i > 0 {
                at_or_left += tree[i];
                i -= i & i.wrapping_neg();
            }
            total += seen as u64 - at_or_left;
            let mut i = position + 1;
            while i < tree.len() {
                tree[i] += 1;
                i += i & i.wrapping_neg();
            }
        }
    }
    total
}
