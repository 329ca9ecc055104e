//! Layering: each node's rank, the length of the longest path of (turned)
//! edges that leads to it, so that every edge points at least one rank down
//! and the first node, from which the search of [`super::cycles`] turned
//! every edge into it, has rank 0. Then two moves that make a picture read
//! as a machine does: a final state that nothing leaves goes to the last
//! rank, and a node nothing leads to (an unreachable state) sits just above
//! the first node it leads to rather than beside the start. Linear in the
//! graph (Kahn's topological order).

use std::collections::VecDeque;

use super::Graph;

/// The rank of each node of `graph`, with the edges `reversed` turned.
pub(super) fn ranks(graph: &Graph, reversed: &[bool]) -> Vec<usize> {
    let count = graph.nodes.len();
    let mut below: Vec<Vec<usize>> = vec![Vec::new(); count];
    let mut above_count = vec![0usize; count];
    for (edge, spec) in graph.edges.iter().enumerate() {
        if spec.from == spec.to || spec.from >= count || spec.to >= count {
            continue;
        }
        let (upper, lower) = if reversed[edge] {
            (spec.to, spec.from)
        } else {
            (spec.from, spec.to)
        };
        below[upper].push(lower);
        above_count[lower] += 1;
    }
    let sources: Vec<bool> = above_count.iter().map(|c| *c == 0).collect();
    let mut rank = vec![0usize; count];
    let mut waiting = above_count;
    let mut ready: VecDeque<usize> = (0..count).filter(|n| waiting[*n] == 0).collect();
    let mut topological = Vec::with_capacity(count);
    while let Some(node) = ready.pop_front() {
        topological.push(node);
        for &lower in &below[node] {
            rank[lower] = rank[lower].max(rank[node] + 1);
            waiting[lower] -= 1;
            if waiting[lower] == 0 {
                ready.push_back(lower);
            }
        }
    }
    let deepest = rank.iter().copied().max().unwrap_or(0);
    for &node in &graph.last {
        if node < count && below[node].is_empty() && Some(node) != graph.first {
            rank[node] = deepest;
        }
    }
    for &node in topological.iter().rev() {
        if sources[node]
            && Some(node) != graph.first
            && let Some(lowest) = below[node].iter().map(|l| rank[*l]).min()
        {
            rank[node] = lowest.saturating_sub(1);
        }
    }
    rank
}
