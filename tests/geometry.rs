//! Geometry of the limit surface: flat nets, exact curvature convergence on smooth
//! regular nets (cylinder, sphere), Gauss–Bonnet and the bending integral on
//! icospheres.

mod common;

use common::{icosphere, perturbed, surface};
use nalgebra::Vector3;
use vesicle::geometry::{Jet, SurfacePoint};
use vesicle::subdivision::box_spline::{regular_basis, LATTICE};
use vesicle::subdivision::{LoopSurface, SurfaceIntegrals, TriangleRule};

/// A regular 12-point patch whose control points sample `map` at the triangular
/// lattice of spacing h; returns the worst |H − H_exact| and |K − K_exact| over the
/// quadrature points of the element.
fn regular_patch_error(
    h: f64,
    map: impl Fn(f64, f64) -> Vector3<f64>,
    exact_h: f64,
    exact_k: f64,
) -> (f64, f64) {
    // Equilateral lattice directions e_v, e_w in the plane.
    let (ev, ew) = ([1.0, 0.0], [0.5, 0.75f64.sqrt()]);
    let ctrl: Vec<Vector3<f64>> = LATTICE
        .iter()
        .map(|&[a, b]| {
            let (a, b) = (a as f64, b as f64);
            map(h * (a * ev[0] + b * ew[0]), h * (a * ev[1] + b * ew[1]))
        })
        .collect();
    let rule = TriangleRule::dunavant(6).unwrap();
    let mut worst = (0.0f64, 0.0f64);
    for p in &rule.points {
        let phi = regular_basis(p[0], p[1]);
        let sp = SurfacePoint::from_jet(&Jet::from_basis(&phi, |i| ctrl[i])).unwrap();
        worst.0 = worst.0.max((sp.mean_curvature - exact_h).abs());
        worst.1 = worst.1.max((sp.gaussian_curvature - exact_k).abs());
    }
    worst
}

/// Observed orders of (H, K) errors between spacings h and h/2, for h = 0.2 .. 0.025.
fn orders(map: impl Fn(f64, f64) -> Vector3<f64> + Copy, eh: f64, ek: f64) -> Vec<(f64, f64)> {
    let errs: Vec<(f64, f64)> = [0.2, 0.1, 0.05, 0.025]
        .iter()
        .map(|&h| regular_patch_error(h, map, eh, ek))
        .collect();
    errs.windows(2)
        .map(|w| {
            (
                (w[0].0 / w[1].0).log2(),
                (w[0].1 / w[1].1).log2().max(f64::NAN),
            )
        })
        .collect()
}

#[test]
fn cylinder_curvatures_converge_quadratically() {
    let r = 1.0;
    // Outward normal with (v, w) counter-clockwise seen from outside.
    let cyl = |x: f64, y: f64| Vector3::new(r * (x / r).sin(), y, r * (x / r).cos());
    let e = regular_patch_error(0.025, cyl, -0.5 / r, 0.0);
    // Measured (`cargo test --release --test geometry -- --nocapture`, temporary
    // print): |ΔH| 5.1e-5, |ΔK| 7.1e-6 at h = 0.025; orders 2.0002–2.004. 4-7x, and
    // the order within 0.02 of 2.
    assert!(e.0 < 2e-4 && e.1 < 5e-5, "cylinder errors {e:?}");
    for (oh, _) in orders(cyl, -0.5 / r, 0.0) {
        assert!((oh - 2.0).abs() < 0.02, "H order {oh}");
    }
}

#[test]
fn sphere_curvatures_converge_quadratically() {
    let r = 2.0;
    // Exponential map of the plane onto the sphere around its north pole.
    let sph = |x: f64, y: f64| {
        let rho = (x * x + y * y).sqrt();
        let th = rho / r;
        let s = if rho > 0.0 { th.sin() / rho } else { 1.0 / r };
        Vector3::new(r * s * x, r * s * y, r * th.cos())
    };
    let e = regular_patch_error(0.025, sph, -1.0 / r, 1.0 / (r * r));
    // Measured as above: |ΔH| = |ΔK| = 1.66e-5; orders 2.0001–2.0035.
    assert!(e.0 < 1e-4 && e.1 < 1e-4, "sphere errors {e:?}");
    for (oh, ok) in orders(sph, -1.0 / r, 1.0 / (r * r)) {
        assert!(
            (oh - 2.0).abs() < 0.02 && (ok - 2.0).abs() < 0.02,
            "orders H {oh} K {ok}"
        );
    }
}

#[test]
fn gauss_bonnet_holds_to_quadrature_accuracy() {
    for level in 3..=5 {
        let mesh = icosphere(level);
        let gb = SurfaceIntegrals::of(&surface(&mesh), &mesh.vertices)
            .unwrap()
            .gauss_bonnet;
        // Measured as above: −6.3e-9, −2.6e-9, −1.2e-9 (levels 3, 4, 5); 4-8x.
        let tol = if level >= 4 { 1e-8 } else { 3e-8 };
        assert!((gb - 1.0).abs() < tol, "level {level}: {gb}");
    }
}

#[test]
fn gauss_bonnet_is_topological_on_perturbed_spheres() {
    // A rough net (5% of the edge length) and a stretched one: still 1, and the
    // remaining error is quadrature error (it falls when the quadrature is refined).
    let mesh = icosphere(4);
    let rough = perturbed(&mesh, 0.05 / 16.0, 21);
    let s = surface(&mesh);
    let gb = SurfaceIntegrals::of(&s, &rough.vertices)
        .unwrap()
        .gauss_bonnet;
    // Measured as above: rough 4.1e-8, stretched −3.3e-9, the degree-2 rule 6.0e-3.
    assert!((gb - 1.0).abs() < 2e-7, "rough: {gb}");
    let stretched = mesh.with_vertices(
        mesh.vertices
            .iter()
            .map(|x| Vector3::new(1.6 * x.x, 0.7 * x.y, x.z + 0.3 * x.x * x.x))
            .collect(),
    );
    let gb = SurfaceIntegrals::of(&s, &stretched.vertices)
        .unwrap()
        .gauss_bonnet;
    assert!((gb - 1.0).abs() < 2e-8, "stretched: {gb}");
    let coarse = LoopSurface::new(&mesh, TriangleRule::dunavant(2).unwrap()).unwrap();
    let gb_coarse = SurfaceIntegrals::of(&coarse, &rough.vertices)
        .unwrap()
        .gauss_bonnet;
    assert!(
        (gb_coarse - 1.0).abs() > 10.0 * (gb - 1.0).abs(),
        "a cruder rule must be worse"
    );
}

#[test]
fn sphere_area_volume_and_bending_integral_converge() {
    let mut prev: Option<f64> = None;
    for level in 2..=5 {
        let mesh = icosphere(level);
        let i = SurfaceIntegrals::of(&surface(&mesh), &mesh.vertices).unwrap();
        let err = i.bending_integral - 1.0;
        assert!(
            err > 0.0,
            "a non-spherical closed surface has W > 1 (Willmore)"
        );
        if let Some(p) = prev {
            let order = (p / err).log2();
            // Measured as above: 1.11, 1.06, 1.04 (levels 3, 4, 5).
            assert!(order > 1.0, "level {level}: bending order {order}");
        }
        prev = Some(err);
        // Measured as above: v̄ − 1 = −6.5e-5, −1.1e-5, −1.6e-6, −2.2e-7 (levels 2–5,
        // order ≈ 2.8): bounded by 4e-4 / 7^(level − 2), 5-6x over each.
        let bound = 4e-4 / 7f64.powi(level as i32 - 2);
        assert!((i.reduced_volume() - 1.0).abs() < bound, "level {level}");
    }
}

// ------------------------------------------------------------------ sampled surface

mod sampled {
    use super::common::icosphere;
    use nalgebra::Vector3;
    use vesicle::geometry::{Jet, SurfacePoint};
    use vesicle::model::{Parameters, SurfaceSampler, Vesicle};
    use vesicle::subdivision::patch;

    /// The control net of an icosphere scaled vertex by vertex until its limit points
    /// lie on the sphere of radius `r` (a fixed point: each vertex's limit point is a
    /// weighted mean of its ring, so the scaling converges in a few sweeps).
    fn ideal_sphere_net(v: &Vesicle, r: f64) -> Vec<Vector3<f64>> {
        let mut x: Vec<Vector3<f64>> = v.mesh.vertices.iter().map(|p| r * p).collect();
        for _ in 0..50 {
            let limit = v.surface.limit_positions(&x);
            for (xi, li) in x.iter_mut().zip(&limit) {
                *xi *= r / li.norm();
            }
        }
        x
    }

    fn fluid(level: u32) -> Vesicle {
        Vesicle::new(&icosphere(level), Parameters::default()).unwrap()
    }

    /// The Loop limit surface of an icosphere net is not a sphere: its curvature
    /// deviates by several % pointwise where the icosahedron's edges were (measured
    /// with this test: max |HR + 1| = 0.054 at level 2, 0.067 at level 3, about what
    /// the quadrature points of the same surface show, 0.075 and 0.058), and the
    /// deviation shrinks only slowly in the mean. The bounds are those measurements
    /// with a margin; exactness of the sampling itself is checked below.
    #[test]
    fn sampled_curvatures_of_a_sphere_are_minus_one_over_r_and_one_over_r_squared() {
        let r = 2.5;
        let mut rms = Vec::new();
        for level in [2, 3] {
            let v = fluid(level);
            let x = ideal_sphere_net(&v, r);
            let s = SurfaceSampler::new(&v).unwrap().sample(&v, &x).unwrap();
            let n = v.n_vertices();
            assert_eq!(s.positions.len(), n + v.mesh.topology().n_edges());
            assert_eq!(s.triangles.len(), 4 * v.mesh.n_faces());
            let dh: Vec<f64> = s.mean_curvature.iter().map(|h| h * r + 1.0).collect();
            let dk: Vec<f64> = s
                .gaussian_curvature
                .iter()
                .map(|k| k * r * r - 1.0)
                .collect();
            let max = |d: &[f64]| d.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let mean = |d: &[f64]| (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt();
            let dr = s
                .positions
                .iter()
                .map(|p| (p.norm() / r - 1.0).abs())
                .fold(0.0, f64::max);
            eprintln!(
                "level {level}: |HR + 1| max {:.3e} rms {:.3e}; |KR² − 1| max {:.3e} rms {:.3e}; |r/R − 1| max {dr:.1e}",
                max(&dh), mean(&dh), max(&dk), mean(&dk)
            );
            assert!(max(&dh) < 0.1 && max(&dk) < 0.2 && dr < 2e-3);
            assert!(mean(&dh) < 0.05 && mean(&dk) < 0.1);
            rms.push(mean(&dh));
            assert!(s.strain.iter().all(|&e| e == 0.0), "a fluid has no strain");
            assert!(s.solid_triangle.iter().all(|&t| !t) && s.boundary_edges.is_empty());
        }
        assert!(rms[1] < rms[0], "{rms:?}");
    }

    /// A sphere net of radius `r` with a smooth parametrization: the icosahedron Loop-
    /// subdivided `level` times, its vertices projected onto the sphere, then moved by
    /// [`ideal_sphere_net`] until their limit points lie on it. (The icosphere's own
    /// net is kinked along the icosahedron's edges, which meet at the valence-5
    /// vertices: its limit curvature there is off by 25%, measured with this test's
    /// loop on `icosphere(level)`.)
    fn smooth_sphere_net(level: u32, r: f64) -> (Vesicle, Vec<Vector3<f64>>) {
        let mut mesh = icosphere(0);
        for _ in 0..level {
            mesh = vesicle::subdivision::refine::loop_subdivide(&mesh).unwrap();
        }
        let projected = mesh.vertices.iter().map(|p| p.normalize()).collect();
        let v = Vesicle::new(&mesh.with_vertices(projected), Parameters::default()).unwrap();
        let x = ideal_sphere_net(&v, r);
        (v, x)
    }

    /// Pointwise limit curvature next to the 12 valence-5 vertices of a sphere net:
    /// |HR + 1| at (t, t) of every face touching one, t = 1/3 down to 1e-4 (the
    /// exact evaluation subdivides towards the corner). Measured (levels 2, 3, 4):
    /// at most 8.7e-3, 1.06e-2, 1.36e-2 (1.3e-2 at level 5): bounded, as Loop's
    /// eigenvalues at valence 5 make it (the rotation-invariant λ² = 0.2045 above the
    /// next Fourier mode 0.1727), but not shrinking with the net: Loop surfaces do
    /// not reproduce quadratics at extraordinary vertices, so the curvature there
    /// keeps an O(1) share of the net's error. The bound is 3x the largest value.
    /// Away from them (face centroids) the error does shrink: 1.14e-2, 4.5e-3, 3.2e-3.
    #[test]
    fn limit_curvature_next_to_valence_5_vertices_of_a_sphere_net_is_bounded() {
        let r = 2.5;
        let mut away = Vec::new();
        for level in 2..=4u32 {
            let (v, x) = smooth_sphere_net(level, r);
            let top = v.mesh.topology();
            let h_error = |face: [u32; 3], ctrl: &[u32], t: f64| {
                let basis = patch::evaluate(top, face, ctrl, t, t).unwrap();
                let jet = Jet::from_basis(&basis, |i| x[ctrl[i] as usize]);
                (SurfacePoint::from_jet(&jet).unwrap().mean_curvature * r + 1.0).abs()
            };
            let (mut near, mut elsewhere, mut faces) = (0.0f64, 0.0f64, 0);
            for (f, face) in v.mesh.faces.iter().enumerate() {
                match (0..3).find(|&k| top.valence(face[k]) == 5) {
                    Some(k) => {
                        // The valence-5 corner first, orientation kept.
                        let g = [face[k], face[(k + 1) % 3], face[(k + 2) % 3]];
                        let ctrl = patch::control_points(top, g).unwrap();
                        for t in [1.0 / 3.0, 0.1, 0.01, 1e-4] {
                            near = near.max(h_error(g, &ctrl, t));
                        }
                        faces += 1;
                    }
                    None => {
                        let ctrl = v.surface.control_points(f);
                        elsewhere = elsewhere.max(h_error(*face, ctrl, 1.0 / 3.0));
                    }
                }
            }
            println!("level {level}: |HR + 1| ≤ {near:.2e} next to valence 5, {elsewhere:.2e} at other centroids");
            assert_eq!(faces, 60);
            assert!(
                near < 4e-2,
                "level {level}: |HR + 1| = {near:e} next to valence 5"
            );
            away.push(elsewhere);
        }
        assert!(away[2] < 0.5 * away[0], "{away:?}");
    }

    #[test]
    fn sampled_points_lie_on_the_limit_surface() {
        let v = fluid(3);
        let x: Vec<Vector3<f64>> = super::common::perturbed(&v.mesh, 0.02, 7).vertices;
        let s = SurfaceSampler::new(&v).unwrap().sample(&v, &x).unwrap();
        // Control vertices: the limit points (the regular ones evaluated by the box
        // spline at a corner, the extraordinary ones by the limit mask).
        let limit = v.surface.limit_positions(&x);
        let n = v.n_vertices();
        let worst = (0..n)
            .map(|i| (s.positions[i] - limit[i]).norm())
            .fold(0.0f64, f64::max);
        assert!(
            worst < 1e-13,
            "control vertices off their limit points by {worst:e}"
        );
        // Edge points: the parametric midpoint of the edge seen from *both* faces.
        let top = v.mesh.topology();
        let refined = vesicle::subdivision::refine::loop_subdivide(&v.mesh).unwrap();
        let mut checked = 0;
        for (f, face) in v.mesh.faces.iter().enumerate() {
            let eab = refined.faces[4 * f][1] as usize;
            let ctrl = v.surface.control_points(f);
            let basis = patch::evaluate(top, *face, ctrl, 0.5, 0.0).unwrap();
            let p: Vector3<f64> = basis
                .iter()
                .zip(ctrl)
                .map(|(b, &c)| b[0] * x[c as usize])
                .sum();
            let d = (p - s.positions[eab]).norm();
            assert!(d < 1e-13, "face {f}: edge point off by {d:e}");
            // The face across the edge (a, b) sees the same point, and the surface is
            // C2 there away from extraordinary corners: the same H and K.
            let [a, b, _] = *face;
            let g = v
                .mesh
                .faces
                .iter()
                .position(|h| [(h[0], h[1]), (h[1], h[2]), (h[2], h[0])].contains(&(b, a)));
            let g = g.unwrap();
            let h = v.mesh.faces[g];
            let vw = if (h[0], h[1]) == (b, a) {
                [0.5, 0.0]
            } else if (h[1], h[2]) == (b, a) {
                [0.5, 0.5]
            } else {
                [0.0, 0.5]
            };
            let gctrl = v.surface.control_points(g);
            let gb = patch::evaluate(top, h, gctrl, vw[0], vw[1]).unwrap();
            let jet = Jet::from_basis(&gb, |i| x[gctrl[i] as usize]);
            let sp = SurfacePoint::from_jet(&jet).unwrap();
            assert!((sp.position - s.positions[eab]).norm() < 1e-13);
            // Curvatures are O(1) on this perturbed unit sphere.
            assert!(
                (sp.mean_curvature - s.mean_curvature[eab]).abs() < 1e-9,
                "face {f}: H {} vs {} across the edge",
                s.mean_curvature[eab],
                sp.mean_curvature
            );
            let dk = (sp.gaussian_curvature - s.gaussian_curvature[eab]).abs();
            assert!(dk < 1e-9, "face {f}: K differs by {dk:e} across the edge");
            checked += 1;
        }
        assert_eq!(checked, v.mesh.n_faces());
    }

    #[test]
    fn strain_is_the_green_lagrange_norm_on_the_solid_only() {
        let parameters = Parameters {
            solid_fraction: Some(0.15),
            ..Parameters::default()
        };
        let v = Vesicle::new(&icosphere(3), parameters).unwrap();
        let sampler = SurfaceSampler::new(&v).unwrap();
        // At the reference the strain vanishes exactly.
        let s0 = sampler.sample(&v, &v.mesh.vertices).unwrap();
        assert!(s0.strain.iter().all(|&e| e == 0.0));
        // A uniform stretch by (1 + a): g = (1 + a)² G, ε = ½((1 + a)² − 1) I.
        let a = 0.01;
        let x: Vec<Vector3<f64>> = v.mesh.vertices.iter().map(|p| (1.0 + a) * p).collect();
        let s = sampler.sample(&v, &x).unwrap();
        let exact = std::f64::consts::SQRT_2 * 0.5 * ((1.0 + a).powi(2) - 1.0);
        let mut on_solid = vec![false; s.positions.len()];
        for (t, tri) in s.triangles.iter().enumerate() {
            if s.solid_triangle[t] {
                for &i in tri {
                    on_solid[i as usize] = true;
                }
            }
        }
        for (i, &e) in s.strain.iter().enumerate() {
            if on_solid[i] {
                assert!((e / exact - 1.0).abs() < 1e-9, "vertex {i}: {e} vs {exact}");
            } else {
                assert_eq!(e, 0.0, "fluid vertex {i}");
            }
        }
        // The solid children are those of solid faces; the boundary separates them.
        let solid = v.solid.as_ref().unwrap();
        for (t, &st) in s.solid_triangle.iter().enumerate() {
            assert_eq!(st, solid.is_solid[t / 4]);
        }
        let control_boundary = v
            .mesh
            .faces
            .iter()
            .enumerate()
            .filter(|(f, _)| solid.is_solid[*f])
            .flat_map(|(_, &[a, b, c])| [(a, b), (b, c), (c, a)])
            .filter(|&(i, j)| {
                let k = v.mesh.topology().apex(j, i).unwrap();
                let other = v.mesh.faces.iter().position(|f| {
                    [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])].contains(&(j, i)) && f.contains(&k)
                });
                other.is_some_and(|o| !solid.is_solid[o])
            })
            .count();
        assert!(control_boundary > 0);
        assert_eq!(s.boundary_edges.len(), 2 * control_boundary);
    }
}
