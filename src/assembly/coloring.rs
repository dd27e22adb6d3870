//! Greedy colouring so that no two items of one colour share a control point.
//! Items of a colour then write disjoint parts of the global gradient and Hessian,
//! so they are assembled in parallel without locks, and every entry receives its
//! contributions in the same order (colour by colour, one item per colour, each
//! item's elements in a fixed order) whatever the number of threads: results are
//! bit-identical for 1 and 2 threads.
//!
//! The items are compact chunks of elements ([`chunks`], [`color_chunks`]) rather
//! than single elements: consecutive elements of a chunk share most of their control
//! points, so the Hessian columns they add into stay in cache, whereas the elements
//! of one colour of an element-wise colouring are spread over the whole mesh by
//! construction (each pass over a colour would sweep the whole Hessian).

use crate::subdivision::LoopSurface;
use std::collections::VecDeque;

/// The elements in chunks of about `size`, grown breadth-first over elements that
/// share a vertex from the lowest unassigned element; within a chunk in the order
/// they were reached, so consecutive elements are neighbours. Depends on the
/// mesh only (never on the thread count).
pub fn chunks(surface: &LoopSurface, size: usize) -> Vec<Vec<u32>> {
    let ne = surface.n_elements();
    let size = size.max(1);
    let mut at_vertex: Vec<Vec<u32>> = vec![Vec::new(); surface.n_vertices()];
    for e in 0..ne {
        for v in surface.face(e) {
            at_vertex[v as usize].push(e as u32);
        }
    }
    let mut assigned = vec![false; ne];
    let mut queue = VecDeque::new();
    let mut chunks = Vec::new();
    for seed in 0..ne {
        if assigned[seed] {
            continue;
        }
        assigned[seed] = true;
        queue.push_back(seed as u32);
        let mut chunk = Vec::with_capacity(size);
        while let Some(e) = queue.pop_front() {
            chunk.push(e);
            for v in surface.face(e as usize) {
                for &f in &at_vertex[v as usize] {
                    if chunk.len() + queue.len() < size && !assigned[f as usize] {
                        assigned[f as usize] = true;
                        queue.push_back(f);
                    }
                }
            }
        }
        chunks.push(chunk);
    }
    chunks
}

/// Chunk indices (into `chunks`), one list per colour, each sorted: no two chunks
/// of a colour share a control point.
pub fn color_chunks(surface: &LoopSurface, chunks: &[Vec<u32>]) -> Vec<Vec<u32>> {
    let items: Vec<Vec<u32>> = chunks
        .iter()
        .map(|chunk| {
            let mut ctrl: Vec<u32> = chunk
                .iter()
                .flat_map(|&e| surface.control_points(e as usize))
                .copied()
                .collect();
            ctrl.sort_unstable();
            ctrl.dedup();
            ctrl
        })
        .collect();
    let items: Vec<&[u32]> = items.iter().map(Vec::as_slice).collect();
    greedy(surface.n_vertices(), &items)
}

/// Greedy colouring of `items` (each a list of vertices below `nv`, no repeats)
/// in index order: each takes the lowest colour none of its vertex-sharing
/// predecessors has.
fn greedy(nv: usize, items: &[&[u32]]) -> Vec<Vec<u32>> {
    // Items touching each vertex.
    let mut touching: Vec<Vec<u32>> = vec![Vec::new(); nv];
    for (i, item) in items.iter().enumerate() {
        for &v in *item {
            touching[v as usize].push(i as u32);
        }
    }
    let mut color = vec![u32::MAX; items.len()];
    let mut used: Vec<u32> = Vec::new(); // used[c] == i+1 marks colour c taken for item i
    let mut classes: Vec<Vec<u32>> = Vec::new();
    for (i, item) in items.iter().enumerate() {
        for &v in *item {
            for &f in &touching[v as usize] {
                let c = color[f as usize];
                if c != u32::MAX {
                    used[c as usize] = i as u32 + 1;
                }
            }
        }
        let c = (0..used.len())
            .find(|&c| used[c] != i as u32 + 1)
            .unwrap_or_else(|| {
                used.push(0);
                classes.push(Vec::new());
                used.len() - 1
            });
        color[i] = c as u32;
        classes[c].push(i as u32);
    }
    classes
}
