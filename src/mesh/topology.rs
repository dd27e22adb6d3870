//! Connectivity of a closed oriented triangle mesh: directed-edge lookup and
//! counter-clockwise ordered one-rings, which the Loop basis needs to find each
//! element's control points.

use super::MeshError;
use std::collections::HashMap;

/// Directed-edge and one-ring connectivity of a validated closed mesh.
#[derive(Clone, Debug)]
pub struct Topology {
    /// `apex[(a, b)]` is the third vertex `c` of the face `(a, b, c)` (counter-clockwise).
    apex: HashMap<(u32, u32), u32>,
    /// Offsets into `ring`: the one-ring of vertex `v` is `ring[ring_start[v]..ring_start[v+1]]`.
    ring_start: Vec<usize>,
    ring: Vec<u32>,
    n_edges: usize,
}

impl Topology {
    /// Builds the connectivity and checks that the faces form a closed, consistently
    /// oriented, genus-0 2-manifold over `n_vertices` vertices.
    pub fn build(faces: &[[u32; 3]], n_vertices: usize) -> Result<Self, MeshError> {
        if faces.is_empty() {
            return Err(MeshError::Empty);
        }
        let mut apex: HashMap<(u32, u32), u32> = HashMap::with_capacity(3 * faces.len());
        let mut count: HashMap<(u32, u32), usize> = HashMap::new();
        for (fi, f) in faces.iter().enumerate() {
            for k in 0..3 {
                let v = f[k];
                if v as usize >= n_vertices {
                    return Err(MeshError::VertexOutOfRange {
                        face: fi,
                        vertex: v,
                        n_vertices,
                    });
                }
                if f[(k + 1) % 3] == v {
                    return Err(MeshError::DegenerateFace {
                        face: fi,
                        vertex: v,
                    });
                }
            }
            for k in 0..3 {
                let (a, b, c) = (f[k], f[(k + 1) % 3], f[(k + 2) % 3]);
                if apex.insert((a, b), c).is_some() {
                    *count.entry((a, b)).or_insert(1) += 1;
                }
            }
        }
        if let Some((&(a, b), &c)) = count.iter().min_by_key(|(e, _)| **e) {
            return Err(MeshError::NonManifoldEdge { a, b, count: c });
        }
        let mut open: Vec<(u32, u32)> = apex
            .keys()
            .filter(|&&(a, b)| !apex.contains_key(&(b, a)))
            .copied()
            .collect();
        if !open.is_empty() {
            open.sort_unstable();
            let (a, b) = open[0];
            return Err(MeshError::OpenEdge { a, b });
        }
        let n_edges = apex.len() / 2;

        // One-rings: walk around each vertex through the apex map. Starting at any
        // outgoing edge (v, w), the next neighbour counter-clockwise is apex(v, w).
        let mut first_out: Vec<Option<u32>> = vec![None; n_vertices];
        let mut out_degree = vec![0usize; n_vertices];
        for &(a, b) in apex.keys() {
            out_degree[a as usize] += 1;
            let slot = &mut first_out[a as usize];
            if slot.is_none_or(|s| b < s) {
                *slot = Some(b);
            }
        }
        let mut ring_start = Vec::with_capacity(n_vertices + 1);
        let mut ring = Vec::with_capacity(apex.len());
        for v in 0..n_vertices {
            ring_start.push(ring.len());
            let Some(start) = first_out[v] else {
                return Err(MeshError::IsolatedVertex { vertex: v as u32 });
            };
            let v32 = v as u32;
            let mut w = start;
            loop {
                ring.push(w);
                w = apex[&(v32, w)];
                if w == start {
                    break;
                }
            }
            let walked = ring.len() - ring_start[v];
            if walked != out_degree[v] {
                return Err(MeshError::NonManifoldVertex {
                    vertex: v32,
                    walked,
                    total: out_degree[v],
                });
            }
        }
        ring_start.push(ring.len());

        let chi = n_vertices as i64 - n_edges as i64 + faces.len() as i64;
        if chi != 2 {
            return Err(MeshError::WrongGenus {
                chi,
                v: n_vertices,
                e: n_edges,
                f: faces.len(),
            });
        }
        Ok(Topology {
            apex,
            ring_start,
            ring,
            n_edges,
        })
    }

    /// Neighbours of `v`, counter-clockwise seen from outside.
    pub fn one_ring(&self, v: u32) -> &[u32] {
        &self.ring[self.ring_start[v as usize]..self.ring_start[v as usize + 1]]
    }

    pub fn valence(&self, v: u32) -> usize {
        self.ring_start[v as usize + 1] - self.ring_start[v as usize]
    }

    /// The third vertex `c` of the face `(a, b, c)`, if the directed edge `(a, b)` exists.
    pub fn apex(&self, a: u32, b: u32) -> Option<u32> {
        self.apex.get(&(a, b)).copied()
    }

    pub fn n_edges(&self) -> usize {
        self.n_edges
    }

    pub fn n_vertices(&self) -> usize {
        self.ring_start.len() - 1
    }

    /// Undirected edges `(a, b)` with `a < b`, sorted.
    pub fn edges(&self) -> Vec<(u32, u32)> {
        let mut e: Vec<(u32, u32)> = self.apex.keys().filter(|(a, b)| a < b).copied().collect();
        e.sort_unstable();
        e
    }
}
