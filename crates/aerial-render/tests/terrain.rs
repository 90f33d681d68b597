//! Terrain and fractal tests against independent references: a brute-force intersector
//! that tests every triangle of the grid (Möller–Trumbore in world space, built only from
//! `Terrain::vertex`), and a fine march of the heightfield along the ray.

use aerial::{DVec3, Ray};
use aerial_render::fractal::{Fractal, FractalSpec};
use aerial_render::shapes::Shape;
use aerial_render::shapes::terrain::{Terrain, TerrainError, TerrainSpec};
use noise::{NoiseFn, Perlin};

mod common;

use common::Rng;

fn spec(resolution: usize, seed: u32) -> TerrainSpec {
    TerrainSpec {
        extent: [-20.0, -10.0, 30.0, 35.0],
        base: 3.0,
        height_scale: 6.0,
        resolution,
        feature_size: 15.0,
        fractal: FractalSpec::Ridged {
            h: 0.9,
            lacunarity: 2.1,
            octaves: 7.5,
            offset: 1.0,
            gain: 2.0,
            seed,
        },
        ..TerrainSpec::default()
    }
}

/// Tolerance of the reference on barycentric coordinates: without one, a ray aimed exactly
/// at a vertex can slip through every triangle meeting there by rounding.
const MT_EPS: f64 = 1e-12;

/// Möller–Trumbore: the ray parameter of the hit inside the triangle (within `MT_EPS`).
fn moller_trumbore(o: DVec3, d: DVec3, v0: DVec3, v1: DVec3, v2: DVec3) -> Option<f64> {
    let (e1, e2) = (v1 - v0, v2 - v0);
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 {
        return None;
    }
    let inv = 1.0 / det;
    let s = o - v0;
    let u = s.dot(p) * inv;
    if !(-MT_EPS..=1.0 + MT_EPS).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = d.dot(q) * inv;
    if v < -MT_EPS || u + v > 1.0 + MT_EPS {
        return None;
    }
    Some(e2.dot(q) * inv)
}

/// Every triangle of the grid, in world space, from the public vertex accessor.
struct BruteForce {
    triangles: Vec<[DVec3; 3]>,
}

impl BruteForce {
    fn new(terrain: &Terrain) -> Self {
        let n = terrain.resolution();
        let v = |i, j| terrain.vertex(i, j).unwrap();
        let mut triangles = Vec::with_capacity(2 * (n - 1) * (n - 1));
        for j in 0..n - 1 {
            for i in 0..n - 1 {
                triangles.push([v(i, j), v(i + 1, j), v(i + 1, j + 1)]);
                triangles.push([v(i, j), v(i + 1, j + 1), v(i, j + 1)]);
            }
        }
        Self { triangles }
    }

    fn nearest(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<f64> {
        let (o, d) = (ray.origin(), ray.direction());
        self.triangles
            .iter()
            .filter_map(|&[a, b, c]| moller_trumbore(o, d, a, b, c))
            .filter(|&t| t > t_min && t < t_max)
            .min_by(f64::total_cmp)
    }
}

#[derive(Clone, Copy, Debug)]
struct Case {
    ray: Ray,
    t_min: f64,
    t_max: f64,
    what: &'static str,
}

/// Camera-like rays (from above, grazing, near-vertical, exactly vertical, from below,
/// from inside the extent under the ground, from outside the extent) and shadow-like rays
/// (from just above a surface point towards a random light).
fn random_cases(terrain: &Terrain, rng: &mut Rng, count: usize) -> Vec<Case> {
    let (lo, hi) = terrain.bounds();
    let span = hi - lo;
    let mut cases = Vec::with_capacity(count);
    let surface_point = |rng: &mut Rng| {
        let x = rng.range(lo.x, hi.x);
        let y = rng.range(lo.y, hi.y);
        DVec3::new(x, y, terrain.height_at(x, y).unwrap())
    };
    for k in 0..count {
        let case = match k % 10 {
            // Camera above the terrain looking down at a random target on the ground.
            0 | 1 => {
                let o = DVec3::new(
                    rng.range(lo.x - 0.5 * span.x, hi.x + 0.5 * span.x),
                    rng.range(lo.y - 0.5 * span.y, hi.y + 0.5 * span.y),
                    rng.range(hi.z, hi.z + span.z * 3.0),
                );
                let target = surface_point(rng);
                Case {
                    ray: Ray::new(o, target - o).unwrap(),
                    t_min: 0.0,
                    t_max: f64::INFINITY,
                    what: "camera",
                }
            }
            // Grazing: nearly horizontal, from within the height range.
            2 => {
                let o = DVec3::new(
                    rng.range(lo.x - 0.2 * span.x, lo.x),
                    rng.range(lo.y, hi.y),
                    rng.range(lo.z + 0.5 * span.z, hi.z + 0.1 * span.z),
                );
                let a = rng.range(-0.6, 0.6);
                let e = rng.range(-0.02, 0.005);
                let d = DVec3::new(a.cos() * e.cos(), a.sin() * e.cos(), e.sin());
                Case {
                    ray: Ray::new(o, d).unwrap(),
                    t_min: 0.0,
                    t_max: f64::INFINITY,
                    what: "grazing",
                }
            }
            // Near-vertical and exactly vertical, down and up.
            3 => {
                let o = DVec3::new(rng.range(lo.x, hi.x), rng.range(lo.y, hi.y), hi.z + 1.0);
                let tilt = if rng.f() < 0.5 { 0.0 } else { 1e-6 };
                let d = DVec3::new(rng.range(-tilt, tilt), rng.range(-tilt, tilt), -1.0);
                Case {
                    ray: Ray::new(o, d).unwrap(),
                    t_min: 0.0,
                    t_max: f64::INFINITY,
                    what: "vertical down",
                }
            }
            4 => {
                let o = DVec3::new(rng.range(lo.x, hi.x), rng.range(lo.y, hi.y), lo.z - 1.0);
                let tilt = if rng.f() < 0.5 { 0.0 } else { 1e-3 };
                let d = DVec3::new(rng.range(-tilt, tilt), rng.range(-tilt, tilt), 1.0);
                Case {
                    ray: Ray::new(o, d).unwrap(),
                    t_min: 0.0,
                    t_max: f64::INFINITY,
                    what: "from below",
                }
            }
            // Starting inside the extent, under the ground, in a random direction.
            5 => {
                let p = surface_point(rng);
                let o = p - DVec3::Z * rng.range(0.01, 0.5);
                let d = DVec3::new(
                    rng.range(-1.0, 1.0),
                    rng.range(-1.0, 1.0),
                    rng.range(-1.0, 1.0),
                );
                Case {
                    ray: Ray::new(o, d).unwrap(),
                    t_min: 0.0,
                    t_max: f64::INFINITY,
                    what: "inside",
                }
            }
            // Shadow rays: from just above the ground towards a light at elevation
            // 0.5°–90°, bounded and unbounded.
            _ => {
                let p = surface_point(rng) + DVec3::Z * 1e-4;
                let az = rng.range(0.0, std::f64::consts::TAU);
                let el = rng.range(0.5f64.to_radians(), std::f64::consts::FRAC_PI_2);
                let d = DVec3::new(az.cos() * el.cos(), az.sin() * el.cos(), el.sin());
                let t_max = if k % 2 == 0 {
                    f64::INFINITY
                } else {
                    rng.range(0.1, span.x)
                };
                Case {
                    ray: Ray::new(p, d).unwrap(),
                    t_min: 0.0,
                    t_max,
                    what: "shadow",
                }
            }
        };
        cases.push(case);
    }
    cases
}

/// Runs `f` over `items` on all cores, collecting results in order.
fn par_map<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let threads = std::thread::available_parallelism().map_or(1, |t| t.get());
    let chunk = items.len().div_ceil(threads).max(1);
    std::thread::scope(|s| {
        let handles: Vec<_> = items
            .chunks(chunk)
            .map(|c| s.spawn(|| c.iter().map(&f).collect::<Vec<_>>()))
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    })
}

fn check_against_brute_force(resolution: usize, rays: usize, seed: u64) {
    let terrain = Terrain::new(&spec(resolution, 7)).unwrap();
    let brute = BruteForce::new(&terrain);
    let mut rng = Rng(seed);
    let cases = random_cases(&terrain, &mut rng, rays);
    let reference = par_map(&cases, |c| brute.nearest(&c.ray, c.t_min, c.t_max));
    let mut hits = 0;
    for (case, expected) in cases.iter().zip(reference) {
        let got = terrain.intersect(&case.ray, case.t_min, case.t_max);
        let occluded = terrain.occludes(&case.ray, case.t_min, case.t_max);
        match (got, expected) {
            (Some(hit), Some(t)) => {
                hits += 1;
                let rel = (hit.t - t).abs() / t.abs().max(1e-300);
                assert!(
                    rel <= 1e-9,
                    "{resolution}² {}: t = {} vs brute force {t} (rel {rel:e}) for {:?}",
                    case.what,
                    hit.t,
                    case.ray
                );
                assert!((hit.point - case.ray.at(hit.t)).length() <= 1e-12 * hit.t.max(1.0));
                // (e) unit normals that point up.
                assert!(
                    (hit.normal.length() - 1.0).abs() < 1e-12,
                    "{:?}",
                    hit.normal
                );
                assert!(hit.normal.z > 0.0, "{:?}", hit.normal);
                assert!(hit.albedo.is_finite());
            }
            (None, None) => {}
            (got, expected) => panic!(
                "{resolution}² {}: quadtree {:?} vs brute force {expected:?} for {:?}",
                case.what,
                got.map(|h| h.t),
                case.ray
            ),
        }
        assert_eq!(
            occluded,
            expected.is_some(),
            "{resolution}² {}: occludes disagrees for {:?}",
            case.what,
            case.ray
        );
    }
    // The mix must exercise both outcomes.
    assert!(hits > rays / 3 && hits < rays, "{hits} hits of {rays}");
}

#[test]
fn quadtree_matches_brute_force_64() {
    check_against_brute_force(64, 2000, 1);
}

#[test]
fn quadtree_matches_brute_force_257() {
    check_against_brute_force(257, 2000, 2);
}

/// Rays aimed exactly at grid vertices, along grid lines and cell diagonals: the places
/// where rounding could let a ray slip between triangles.
#[test]
fn no_leaks_at_vertices_edges_and_diagonals() {
    let terrain = Terrain::new(&spec(33, 3)).unwrap();
    let brute = BruteForce::new(&terrain);
    let n = terrain.resolution();
    let mut rng = Rng(3);
    let mut cases = 0;
    for j in 1..n - 1 {
        for i in 1..n - 1 {
            let v = terrain.vertex(i, j).unwrap();
            let w = terrain.vertex(i + 1, j + 1).unwrap();
            let e = terrain.vertex(i + 1, j).unwrap();
            for target in [v, 0.5 * (v + w), 0.5 * (v + e)] {
                for d in [
                    -DVec3::Z,
                    DVec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), -1.0),
                    DVec3::new(1.0, 0.0, -0.3),
                    DVec3::new(0.0, -1.0, -0.3),
                    DVec3::new(1.0, 1.0, -0.2),
                ] {
                    let d = d.normalize();
                    let ray = Ray::new(target - 3.0 * d, d).unwrap();
                    let hit = terrain.intersect(&ray, 0.0, f64::INFINITY);
                    let expected = brute.nearest(&ray, 0.0, f64::INFINITY);
                    let hit = hit.unwrap_or_else(|| panic!("leak at {target:?} along {d:?}"));
                    let t = expected.expect("brute force misses");
                    assert!((hit.t - t).abs() <= 1e-9 * t, "{} vs {t}", hit.t);
                    assert!(terrain.occludes(&ray, 0.0, f64::INFINITY));
                    cases += 1;
                }
            }
        }
    }
    assert!(cases > 10_000);
}

/// (b) A fine march of z(t) − height(x(t), y(t)) finds its first sign change where the
/// quadtree finds the hit.
#[test]
fn marching_finds_the_same_crossing() {
    let terrain = Terrain::new(&spec(257, 11)).unwrap();
    let (lo, hi) = terrain.bounds();
    let cell = (hi.x - lo.x) / 256.0;
    let step = 0.05 * cell;
    let mut rng = Rng(5);
    let mut compared = 0;
    let mut missed_by_march = 0;
    let rays = 400;
    for _ in 0..rays {
        let o = DVec3::new(
            rng.range(lo.x, hi.x),
            rng.range(lo.y, hi.y),
            rng.range(hi.z, hi.z + 10.0),
        );
        let az = rng.range(0.0, std::f64::consts::TAU);
        let el = -rng.range(0.02, 1.2);
        let d = DVec3::new(az.cos() * el.cos(), az.sin() * el.cos(), el.sin());
        let ray = Ray::new(o, d).unwrap();
        let g = |t: f64| {
            let p = ray.at(t);
            terrain.height_at(p.x, p.y).map(|h| p.z - h)
        };
        let hit = terrain.intersect(&ray, 0.0, f64::INFINITY);
        if let Some(hit) = hit {
            let residual = g(hit.t).expect("hit inside the extent");
            assert!(residual.abs() < 1e-9, "surface residual {residual:e}");
        }
        // March until the sign changes or the ray leaves the extent.
        let mut t = 0.0;
        let mut crossing = None;
        while let Some(now) = g(t + step) {
            if now <= 0.0 {
                crossing = Some((t, t + step));
                break;
            }
            t += step;
        }
        match (crossing, hit) {
            (Some((t0, t1)), Some(hit)) => {
                compared += 1;
                assert!(
                    hit.t <= t1 + 1e-9,
                    "quadtree {} after march [{t0}, {t1}]",
                    hit.t
                );
                if hit.t < t0 - 1e-9 {
                    // The ray dipped under the surface and out again within one step.
                    missed_by_march += 1;
                }
            }
            (None, Some(_)) => missed_by_march += 1,
            (Some((t0, t1)), None) => panic!("march crosses in [{t0}, {t1}], quadtree misses"),
            (None, None) => {}
        }
    }
    assert!(compared > rays / 2, "{compared}");
    assert!(missed_by_march * 100 <= rays, "{missed_by_march}");
}

#[test]
fn degenerate_and_extreme_rays_never_panic_or_nan() {
    let terrain = Terrain::new(&spec(64, 1)).unwrap();
    let (lo, hi) = terrain.bounds();
    let mid = 0.5 * (lo + hi);
    // Exactly vertical through a vertex, and horizontal through the middle.
    let v = terrain.vertex(10, 20).unwrap();
    for (o, d) in [
        (v + DVec3::Z, -DVec3::Z),
        (v - DVec3::Z * 100.0, DVec3::Z),
        (DVec3::new(lo.x - 1.0, mid.y, mid.z), DVec3::X),
        (DVec3::new(mid.x, hi.y + 1.0, mid.z), -DVec3::Y),
        (
            DVec3::new(1e300, 1e300, 1e300),
            DVec3::new(-1.0, -1.0, -1.0),
        ),
        (DVec3::new(-1e300, mid.y, mid.z), DVec3::X),
        (mid, DVec3::new(1e-300, 0.0, -1.0)),
        (
            DVec3::new(mid.x, mid.y, hi.z + 1.0),
            DVec3::new(1.0, 1e-310, 0.0),
        ),
    ] {
        let ray = Ray::new(o, d).unwrap();
        for (t_min, t_max) in [
            (0.0, f64::INFINITY),
            (f64::NEG_INFINITY, f64::INFINITY),
            (1.0, 0.5),
            (f64::NAN, 1.0),
            (0.0, f64::NAN),
            (0.0, 0.0),
        ] {
            if let Some(h) = terrain.intersect(&ray, t_min, t_max) {
                assert!(h.t > t_min && h.t < t_max);
                assert!(h.point.is_finite() && h.normal.is_finite() && h.albedo.is_finite());
                assert!(h.normal.z > 0.0);
            }
            terrain.occludes(&ray, t_min, t_max);
        }
    }
    // Vertical rays hit exactly at the vertex height.
    let down = Ray::new(v + DVec3::Z, -DVec3::Z).unwrap();
    let hit = terrain.intersect(&down, 0.0, f64::INFINITY).unwrap();
    assert!(
        (hit.point.z - v.z).abs() < 1e-12,
        "{} vs {}",
        hit.point.z,
        v.z
    );
    let up = Ray::new(v - DVec3::Z, DVec3::Z).unwrap();
    assert!((terrain.intersect(&up, 0.0, f64::INFINITY).unwrap().t - 1.0).abs() < 1e-12);
    // A vertical ray outside the extent misses.
    let outside = Ray::new(DVec3::new(lo.x - 1e-3, mid.y, hi.z + 1.0), -DVec3::Z).unwrap();
    assert!(terrain.intersect(&outside, 0.0, f64::INFINITY).is_none());
    // t limits are exclusive and respected.
    assert!(terrain.intersect(&down, 0.0, 1.0 - 1e-9).is_none());
    assert!(!terrain.occludes(&down, 0.0, 1.0 - 1e-9));
    assert!(terrain.occludes(&down, 0.0, 1.0 + 1e-9));
}

#[test]
fn smallest_grid_is_two_triangles() {
    let terrain = Terrain::new(&spec(2, 1)).unwrap();
    let brute = BruteForce::new(&terrain);
    let mut rng = Rng(9);
    for case in random_cases(&terrain, &mut rng, 500) {
        let got = terrain
            .intersect(&case.ray, case.t_min, case.t_max)
            .map(|h| h.t);
        let expected = brute.nearest(&case.ray, case.t_min, case.t_max);
        assert_eq!(got.is_some(), expected.is_some(), "{case:?}");
        if let (Some(a), Some(b)) = (got, expected) {
            assert!((a - b).abs() <= 1e-9 * b);
        }
    }
}

/// (d) Snow far above the snow line, rock far below (slope rule off).
#[test]
fn snow_above_the_line_rock_below() {
    let mut s = spec(129, 4);
    s.snow_slope = 90.0;
    s.snow_blend = 0.5;
    let probe = Terrain::new(&s).unwrap();
    let (lo, hi) = probe.bounds();
    s.snow_line = 0.5 * (lo.z + hi.z) - s.base;
    let terrain = Terrain::new(&s).unwrap();
    let (rock, snow) = (DVec3::from(s.rock), DVec3::from(s.snow));
    let mut rng = Rng(4);
    let (mut snowy, mut rocky) = (0, 0);
    for _ in 0..2000 {
        let o = DVec3::new(rng.range(lo.x, hi.x), rng.range(lo.y, hi.y), hi.z + 1.0);
        let hit = terrain
            .intersect(&Ray::new(o, -DVec3::Z).unwrap(), 0.0, f64::INFINITY)
            .unwrap();
        let height = hit.point.z - s.base;
        if height > s.snow_line + s.snow_blend {
            assert_eq!(hit.albedo, snow, "at height {height}");
            snowy += 1;
        } else if height < s.snow_line - s.snow_blend {
            assert_eq!(hit.albedo, rock, "at height {height}");
            rocky += 1;
        }
    }
    assert!(snowy > 50 && rocky > 50, "{snowy} snowy, {rocky} rocky");
    // With the slope rule on, steep faces above the line stay rock.
    s.snow_slope = 20.0;
    let steep = Terrain::new(&s).unwrap();
    let mut found_steep = false;
    for _ in 0..2000 {
        let o = DVec3::new(rng.range(lo.x, hi.x), rng.range(lo.y, hi.y), hi.z + 1.0);
        let hit = steep
            .intersect(&Ray::new(o, -DVec3::Z).unwrap(), 0.0, f64::INFINITY)
            .unwrap();
        if hit.point.z - s.base > s.snow_line + s.snow_blend
            && hit.normal.z < 25f64.to_radians().cos()
        {
            assert_eq!(hit.albedo, rock);
            found_steep = true;
        }
    }
    assert!(found_steep);
}

#[test]
fn terrain_is_deterministic_and_heights_follow_the_fractal() {
    let s = spec(65, 21);
    let (a, b) = (Terrain::new(&s).unwrap(), Terrain::new(&s).unwrap());
    let fractal = Fractal::new(&s.fractal).unwrap();
    for j in 0..65 {
        for i in 0..65 {
            let v = a.vertex(i, j).unwrap();
            assert_eq!(v, b.vertex(i, j).unwrap());
            // Heights are the fractal at (x, y)/feature_size on the slice z = 1/π,
            // stored as f32.
            let p = DVec3::new(
                v.x / s.feature_size,
                v.y / s.feature_size,
                std::f64::consts::FRAC_1_PI,
            );
            let expected = (s.height_scale * fractal.value(p)) as f32;
            assert_eq!(v.z - s.base, f64::from(expected));
            assert_eq!(a.height_at(v.x, v.y), Some(v.z));
        }
    }
    assert!(a.vertex(65, 0).is_none() && a.vertex(0, 65).is_none());
    let other = Terrain::new(&spec(65, 22)).unwrap();
    assert_ne!(a.vertex(30, 30), other.vertex(30, 30));
}

#[test]
fn spec_parses_with_defaults_and_rejects_unknown_fields() {
    let s: TerrainSpec = serde_json::from_str(
        r#"{"extent": [0, 0, 10, 20], "resolution": 65,
            "fractal": {"kind": "hybrid", "octaves": 6.5, "seed": 3}}"#,
    )
    .unwrap();
    assert_eq!(s.extent, [0.0, 0.0, 10.0, 20.0]);
    assert_eq!(s.resolution, 65);
    assert_eq!(
        s.fractal,
        FractalSpec::Hybrid {
            h: 0.25,
            lacunarity: 2.0,
            octaves: 6.5,
            offset: 0.7,
            seed: 3
        }
    );
    assert_eq!(s.snow_line, TerrainSpec::default().snow_line);
    Terrain::new(&s).unwrap();
    let d: TerrainSpec = serde_json::from_str("{}").unwrap();
    assert_eq!(d, TerrainSpec::default());
    assert_eq!(d.resolution, 512);
    assert_eq!(d.fractal, FractalSpec::ridged());
    for bad in [
        r#"{"resolutoin": 64}"#,
        r#"{"fractal": {"kind": "fbm", "gain": 2}}"#,
        r#"{"fractal": {"kind": "perlin"}}"#,
        r#"{"fractal": {"octaves": 3}}"#,
    ] {
        assert!(serde_json::from_str::<TerrainSpec>(bad).is_err(), "{bad}");
    }
}

#[test]
fn errors_name_the_field() {
    let ok = TerrainSpec {
        resolution: 8,
        ..TerrainSpec::default()
    };
    let cases: Vec<(TerrainSpec, &str)> = vec![
        (
            TerrainSpec {
                extent: [0.0, 0.0, 0.0, 1.0],
                ..ok.clone()
            },
            "extent",
        ),
        (
            TerrainSpec {
                extent: [0.0, 1.0, 1.0, 1.0],
                ..ok.clone()
            },
            "extent",
        ),
        (
            TerrainSpec {
                extent: [0.0, 0.0, f64::NAN, 1.0],
                ..ok.clone()
            },
            "extent",
        ),
        (
            TerrainSpec {
                extent: [-f64::MAX, 0.0, f64::MAX, 1.0],
                ..ok.clone()
            },
            "extent",
        ),
        (
            TerrainSpec {
                resolution: 1,
                ..ok.clone()
            },
            "resolution",
        ),
        (
            TerrainSpec {
                resolution: 8193,
                ..ok.clone()
            },
            "resolution",
        ),
        (
            TerrainSpec {
                base: f64::INFINITY,
                ..ok.clone()
            },
            "base",
        ),
        (
            TerrainSpec {
                height_scale: f64::NAN,
                ..ok.clone()
            },
            "height_scale",
        ),
        (
            TerrainSpec {
                height_scale: 1e300,
                ..ok.clone()
            },
            "height_scale",
        ),
        (
            TerrainSpec {
                feature_size: 0.0,
                ..ok.clone()
            },
            "feature_size",
        ),
        (
            TerrainSpec {
                rock: [0.1, 1.5, 0.1],
                ..ok.clone()
            },
            "rock",
        ),
        (
            TerrainSpec {
                snow: [0.1, f64::NAN, 0.1],
                ..ok.clone()
            },
            "snow",
        ),
        (
            TerrainSpec {
                snow_line: f64::NAN,
                ..ok.clone()
            },
            "snow_line",
        ),
        (
            TerrainSpec {
                snow_blend: -1.0,
                ..ok.clone()
            },
            "snow_blend",
        ),
        (
            TerrainSpec {
                snow_slope: 0.0,
                ..ok.clone()
            },
            "snow_slope",
        ),
        (
            TerrainSpec {
                snow_slope: 91.0,
                ..ok.clone()
            },
            "snow_slope",
        ),
        (
            TerrainSpec {
                fractal: FractalSpec::Fbm {
                    h: 1.0,
                    lacunarity: 0.5,
                    octaves: 4.0,
                    seed: 0,
                },
                ..ok.clone()
            },
            "fractal.lacunarity",
        ),
    ];
    for (spec, field) in cases {
        let err = Terrain::new(&spec).unwrap_err();
        assert_eq!(err.field(), field, "{err}");
        assert!(err.to_string().contains(field), "{err}");
    }
    assert!(matches!(
        Terrain::new(&TerrainSpec {
            fractal: FractalSpec::Ridged {
                h: 1.0,
                lacunarity: 2.0,
                octaves: 0.0,
                offset: 1.0,
                gain: 2.0,
                seed: 0
            },
            ..ok
        }),
        Err(TerrainError::Fractal(_))
    ));
}

// ---- (c) fractals ----

fn sample_points(rng: &mut Rng, count: usize, scale: f64) -> Vec<DVec3> {
    (0..count)
        .map(|_| {
            DVec3::new(
                rng.range(-scale, scale),
                rng.range(-scale, scale),
                rng.range(-scale, scale),
            )
        })
        .collect()
}

#[test]
fn fractals_are_deterministic_per_seed_and_seeds_differ() {
    let mut rng = Rng(17);
    let points = sample_points(&mut rng, 200, 50.0);
    for kind in [
        FractalSpec::fbm(),
        FractalSpec::ridged(),
        FractalSpec::hybrid(),
    ] {
        let with_seed = |seed: u32| {
            let mut s = kind;
            match &mut s {
                FractalSpec::Fbm { seed: x, .. }
                | FractalSpec::Ridged { seed: x, .. }
                | FractalSpec::Hybrid { seed: x, .. } => *x = seed,
            }
            Fractal::new(&s).unwrap()
        };
        let (a, b, c) = (with_seed(5), with_seed(5), with_seed(6));
        let mut differ = 0;
        for &p in &points {
            assert_eq!(
                a.value(p).to_bits(),
                b.value(p).to_bits(),
                "{}",
                kind.kind()
            );
            if (a.value(p) - c.value(p)).abs() > 1e-6 {
                differ += 1;
            }
        }
        assert!(differ > 190, "{}: only {differ} points differ", kind.kind());
    }
}

#[test]
fn fbm_with_one_octave_is_the_basis_noise() {
    let mut rng = Rng(23);
    for seed in [0, 1, 12345] {
        let perlin = Perlin::new(seed);
        for h in [0.0, 0.5, 1.0] {
            let one = Fractal::new(&FractalSpec::Fbm {
                h,
                lacunarity: 2.0,
                octaves: 1.0,
                seed,
            })
            .unwrap();
            let two = Fractal::new(&FractalSpec::Fbm {
                h,
                lacunarity: 1.9,
                octaves: 2.0,
                seed,
            })
            .unwrap();
            let half = Fractal::new(&FractalSpec::Fbm {
                h,
                lacunarity: 2.0,
                octaves: 0.5,
                seed,
            })
            .unwrap();
            // The basis is the crate's Perlin noise, bit for bit.
            for p in sample_points(&mut rng, 100, 100.0) {
                let n = perlin.get(p.to_array());
                // Amplitude of the first octave: ω₀ = 1.
                assert_eq!(one.value(p), n);
                assert_eq!(one.basis(p), n);
                assert_eq!(half.value(p), 0.5 * n);
                let second = 1.9f64.powf(-h) * perlin.get((1.9 * p).to_array());
                assert!((two.value(p) - (n + second)).abs() < 1e-15);
            }
            // Far out (where the crate's own conversion to integers would panic), the
            // same noise by its period of 256.
            let p = DVec3::new(12.25, 45.5, 78.875);
            let far = 2f64.powi(44);
            for shifted in [
                p + DVec3::new(far, -far, 4.0 * far),
                p + DVec3::new(-16.0 * far, 0.0, 0.0),
            ] {
                assert_eq!(one.value(shifted), perlin.get(p.to_array()));
            }
        }
    }
}

#[test]
fn multifractals_stay_finite_and_bounded() {
    let mut rng = Rng(29);
    let mut points = sample_points(&mut rng, 300, 10.0);
    points.extend(sample_points(&mut rng, 100, 1e9));
    points.push(DVec3::ZERO);
    points.push(DVec3::splat(-1e300));
    let mut specs = vec![
        FractalSpec::fbm(),
        FractalSpec::ridged(),
        FractalSpec::hybrid(),
    ];
    for (h, lacunarity, octaves, offset, gain) in [
        (1.0, 2.0, 30.0, 1.0, 2.0),
        (0.0, 3.0, 12.3, 1.3, 10.0),
        (-0.5, 1.5, 20.0, 0.0, -1.0),
        (0.25, 2.5, 0.3, 0.7, 0.5),
        (0.1, 1.01, 30.0, 2.0, 1.0),
    ] {
        specs.push(FractalSpec::Ridged {
            h,
            lacunarity,
            octaves,
            offset,
            gain,
            seed: 3,
        });
        specs.push(FractalSpec::Hybrid {
            h,
            lacunarity,
            octaves,
            offset,
            seed: 3,
        });
        specs.push(FractalSpec::Fbm {
            h,
            lacunarity,
            octaves,
            seed: 3,
        });
    }
    for spec in specs {
        let f = Fractal::new(&spec).unwrap();
        let bound = f.bound();
        assert!(bound.is_finite() && bound > 0.0, "{spec:?}: {bound}");
        let mut largest = 0.0f64;
        for &p in &points {
            let v = f.value(p);
            assert!(
                v.is_finite() && v.abs() <= bound,
                "{spec:?} at {p}: {v} (bound {bound})"
            );
            if matches!(spec, FractalSpec::Ridged { .. }) {
                assert!(v >= 0.0);
            }
            largest = largest.max(v.abs());
        }
        assert!(largest > 0.0, "{spec:?}");
    }
}

/// The `kind = "terrain"` table of docs/scene-format.md against `TerrainSpec::default()`:
/// every field has a row, and the numbers in its default column are the default's.
#[test]
fn every_terrain_key_is_documented_with_its_default() {
    common::assert_documented_defaults(
        "### `kind = \"terrain\"`",
        toml::Value::try_from(TerrainSpec::default()).unwrap(),
        &[],
        11,
        "ridged",
    );
}

/// Two tiles of one fractal side by side, [−50, 0] and [0, 50] in x by [−25, 25] in y at
/// 65 samples, against one terrain over [−50, 50]² at 129 (the same spacing, 50/64, and
/// the same vertices where they overlap, so x = 0 is a vertex column of all three): along
/// the shared edge all three give the same shading normal, so tiles shade
/// as one terrain. Before the ring of heights past the borders, the border normals were
/// one-sided and the tiles' differed by 16° on average, 68° at worst.
#[test]
fn side_by_side_tiles_shade_as_one_terrain_along_their_edge() {
    let tile = |extent: [f64; 4], resolution: usize| {
        Terrain::new(&TerrainSpec {
            extent,
            resolution,
            ..spec(resolution, 7)
        })
        .unwrap()
    };
    let west = tile([-50.0, -25.0, 0.0, 25.0], 65);
    let east = tile([0.0, -25.0, 50.0, 25.0], 65);
    let whole = tile([-50.0, -50.0, 50.0, 50.0], 129);
    let mut worst: f64 = 0.0;
    for k in 0..200 {
        let y = -24.9 + 49.8 * f64::from(k) / 199.0;
        let down = |x: f64| Ray::new(DVec3::new(x, y, 100.0), -DVec3::Z).unwrap();
        let normal =
            |t: &Terrain, x: f64| t.intersect(&down(x), 0.0, f64::INFINITY).unwrap().normal;
        let one = normal(&whole, 0.0);
        for n in [normal(&west, 0.0), normal(&east, 0.0)] {
            worst = worst.max(n.angle_between(one));
        }
    }
    assert!(
        worst < 1e-6,
        "worst angle {worst:e} rad between the tiles' and the whole's normals"
    );
}
