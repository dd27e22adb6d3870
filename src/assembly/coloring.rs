//! Greedy colouring of elements so that no two elements of one colour share a
//! control point. Elements of a colour then write disjoint parts of the global
//! gradient and Hessian, so they are assembled in parallel without locks, and
//! every entry receives its contributions in the same order (colour by colour,
//! one per colour) whatever the number of threads: results are bit-identical
//! for 1 and 2 threads.

use crate::subdivision::LoopSurface;

/// Element lists, one per colour, each sorted.
pub fn color_elements(surface: &LoopSurface) -> Vec<Vec<u32>> {
    let nv = surface.n_vertices();
    let ne = surface.n_elements();
    // Elements touching each vertex.
    let mut touching: Vec<Vec<u32>> = vec![Vec::new(); nv];
    for e in 0..ne {
        for &v in surface.control_points(e) {
            touching[v as usize].push(e as u32);
        }
    }
    let mut color = vec![u32::MAX; ne];
    let mut used: Vec<u32> = Vec::new(); // used[c] == e+1 marks colour c taken for element e
    let mut classes: Vec<Vec<u32>> = Vec::new();
    for e in 0..ne {
        for &v in surface.control_points(e) {
            for &f in &touching[v as usize] {
                let c = color[f as usize];
                if c != u32::MAX {
                    used[c as usize] = e as u32 + 1;
                }
            }
        }
        let c = (0..used.len())
            .find(|&c| used[c] != e as u32 + 1)
            .unwrap_or_else(|| {
                used.push(0);
                classes.push(Vec::new());
                used.len() - 1
            });
        color[e] = c as u32;
        classes[c].push(e as u32);
    }
    classes
}
