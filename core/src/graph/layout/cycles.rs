//! Cycle removal: the edges to turn round so that the rest is acyclic. A
//! depth-first search from the first node (then from every node it did not
//! reach, in order) turns round each edge that leads back to a node on the
//! search's path; following the edges in their order keeps a machine's
//! forward branches pointing down. Iterative, so a long chain of states
//! does not exhaust the stack. Self-loops are never turned.

use super::Graph;

/// For each edge of `graph`, whether the layout turns it round.
pub(super) fn reversed_edges(graph: &Graph) -> Vec<bool> {
    let count = graph.nodes.len();
    let mut outgoing: Vec<Vec<usize>> = vec![Vec::new(); count];
    for (index, edge) in graph.edges.iter().enumerate() {
        if edge.from != edge.to && edge.from < count && edge.to < count {
            outgoing[edge.from].push(index);
        }
    }
    #[derive(Clone, Copy, PartialEq)]
    enum Mark {
        New,
        OnPath,
        Done,
    }
    let mut mark = vec![Mark::New; count];
    let mut reversed = vec![false; graph.edges.len()];
    let roots = graph.first.into_iter().chain(0..count);
    // Each frame: a node and how many of its edges were followed.
    let mut stack: Vec<(usize, usize)> = Vec::new();
    for root in roots {
        if root >= count || mark[root] != Mark::New {
            continue;
        }
        mark[root] = Mark::OnPath;
        stack.push((root, 0));
        while let Some(frame) = stack.last_mut() {
            let (node, next) = *frame;
            let Some(&edge) = outgoing[node].get(next) else {
                mark[node] = Mark::Done;
                stack.pop();
                continue;
            };
            frame.1 += 1;
            let to = graph.edges[edge].to;
            match mark[to] {
                Mark::New => {
                    mark[to] = Mark::OnPath;
                    stack.push((to, 0));
                }
                Mark::OnPath => reversed[edge] = true,
                Mark::Done => {}
            }
        }
    }
    reversed
}
