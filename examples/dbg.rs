use vesicle::geometry::SurfaceIntegrals;
use vesicle::subdivision::{LoopSurface, TriangleRule};
#[path = "../tests/common/mod.rs"]
mod common;
fn main() {
    for level in [3, 4, 5] {
        let mesh = common::icosphere(level);
        for amp in [0.3, 0.05] {
            let p = common::perturbed(&mesh, amp / 2f64.powi(level as i32), 1);
            for deg in [2, 5, 6] {
                let s = LoopSurface::with_irregular_depth(&mesh, TriangleRule::dunavant(deg).unwrap(), 3).unwrap();
                let ip = SurfaceIntegrals::of(&s, &p.vertices).unwrap();
                // refined composite everywhere: use depth on all? approximate by splitting all elements: emulate via loop_subdivide
                let fine = vesicle::subdivision::refine::loop_subdivide(&p).unwrap();
                let sf = LoopSurface::with_irregular_depth(&fine, TriangleRule::dunavant(deg).unwrap(), 3).unwrap();
                let ipf = SurfaceIntegrals::of(&sf, &fine.vertices).unwrap();
                let fine2 = vesicle::subdivision::refine::loop_subdivide(&fine).unwrap();
                let sf2 = LoopSurface::with_irregular_depth(&fine2, TriangleRule::dunavant(deg).unwrap(), 3).unwrap();
                let ipf2 = SurfaceIntegrals::of(&sf2, &fine2.vertices).unwrap();
                println!("L{level} amp {amp} deg {deg}: GB-1 {:+.3e}  same surface, 4x pts {:+.3e} 16x {:+.3e}", ip.gauss_bonnet - 1.0, ipf.gauss_bonnet - 1.0, ipf2.gauss_bonnet-1.0);
            }
        }
    }
}
