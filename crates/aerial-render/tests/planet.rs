//! Relief planet tests against independent references:
//! - a brute-force intersector that rebuilds every patch of the mesh from the public
//!   `Planet::vertex` accessor (its own 3 × 3 solve by Gaussian elimination, the plain
//!   quadratic formula, the cone test by triple products of the vertex directions) and
//!   tests every triangle;
//! - the exact sphere (closed form) for `amplitude` = 0 and for a sea above every peak;
//! - a dense march of |p| − ρ(p/|p|) along the ray, ρ the mesh radius by point location;
//! - the fractal itself, for the mesh's interpolation error (printed).

use aerial::{DVec3, Ray};
use aerial_render::Rgb;
use aerial_render::fractal::FractalSpec;
use aerial_render::shapes::{Planet, PlanetError, PlanetSpec, Shape, Sphere};

mod common;

use common::Rng;

const CENTER: DVec3 = DVec3::new(0.3, -0.2, 0.1);

fn rough(resolution: usize, seed: u32) -> PlanetSpec {
    PlanetSpec {
        center: CENTER.to_array(),
        radius: 1.0,
        amplitude: 0.12,
        feature_size: 0.6,
        resolution,
        fractal: FractalSpec::Ridged {
            h: 0.8,
            lacunarity: 2.0,
            octaves: 6.0,
            offset: 1.0,
            gain: 2.0,
            seed,
        },
        ..PlanetSpec::default()
    }
}

/// Solves A·x = b by Gaussian elimination with partial pivoting.
fn solve3(mut a: [[f64; 3]; 3], mut b: [f64; 3]) -> Option<[f64; 3]> {
    for col in 0..3 {
        let piv = (col..3).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        a.swap(col, piv);
        b.swap(col, piv);
        if a[col][col] == 0.0 {
            return None;
        }
        for row in col + 1..3 {
            let f = a[row][col] / a[col][col];
            let pivot_row = a[col];
            for (x, p) in a[row].iter_mut().zip(pivot_row).skip(col) {
                *x -= f * p;
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = [0.0; 3];
    for row in (0..3).rev() {
        let s: f64 = (row + 1..3).map(|k| a[row][k] * x[k]).sum();
        x[row] = (b[row] - s) / a[row][row];
    }
    Some(x)
}

/// One patch: the sphere |p|² − L·p − K = 0 (p relative to the centre) over the cone of
/// the directions of v₀, v₁, v₂.
struct Patch {
    v: [DVec3; 3],
    l: DVec3,
}

struct BruteForce {
    patches: Vec<Patch>,
    k: f64,
}

impl BruteForce {
    fn new(planet: &Planet) -> Self {
        let n = planet.resolution();
        let k = planet.patch_constant();
        let mut patches = Vec::new();
        for face in 0..6 {
            for j in 0..n {
                for i in 0..n {
                    let at = |a, b| planet.vertex(face, a, b).unwrap() - CENTER;
                    for tri in [
                        [at(i, j), at(i + 1, j), at(i + 1, j + 1)],
                        [at(i, j), at(i + 1, j + 1), at(i, j + 1)],
                    ] {
                        let rows = tri.map(|v| v.to_array());
                        let rhs = tri.map(|v| v.length_squared() - k);
                        let l = DVec3::from(solve3(rows, rhs).unwrap());
                        patches.push(Patch { v: tri, l });
                    }
                }
            }
        }
        Self { patches, k }
    }

    fn nearest(&self, o: DVec3, d: DVec3, t_min: f64) -> Option<f64> {
        let o = o - CENTER;
        let mut best: Option<f64> = None;
        for p in &self.patches {
            // t² + B·t + C = 0.
            let b = 2.0 * o.dot(d) - p.l.dot(d);
            let c = o.length_squared() - p.l.dot(o) - self.k;
            let disc = b * b - 4.0 * c;
            if disc < 0.0 {
                continue;
            }
            let s = disc.sqrt();
            for t in [(-b - s) / 2.0, (-b + s) / 2.0] {
                if t <= t_min || best.is_some_and(|bt| t >= bt) {
                    continue;
                }
                let x = o + t * d;
                let [a, mut bb, mut cc] = p.v;
                // Orient the cone counter-clockwise seen from outside.
                if a.dot(bb.cross(cc)) < 0.0 {
                    std::mem::swap(&mut bb, &mut cc);
                }
                let tol = 1e-9;
                let inside = [(a, bb), (bb, cc), (cc, a)]
                    .iter()
                    .all(|(u, w)| x.dot(u.cross(*w)) >= -tol * x.length() * u.cross(*w).length());
                if inside {
                    best = Some(t);
                }
            }
        }
        best
    }
}

/// Rays of several families: from far away at the planet, grazing the relief, from just
/// above the ground upward (shadow rays), and from inside the relief shell.
fn random_ray(rng: &mut Rng) -> Ray {
    let family = rng.next_u64() % 4;
    let (o, target) = match family {
        0 => (
            rng.unit() * rng.range(2.0, 6.0),
            rng.unit() * rng.range(0.0, 1.2),
        ),
        1 => {
            let o = rng.unit() * rng.range(1.5, 3.0);
            let t = rng.unit();
            let t = (t - t.dot(o.normalize()) * o.normalize()).normalize() * rng.range(0.95, 1.3);
            (o, t)
        }
        2 => {
            let u = rng.unit();
            (
                u * rng.range(1.0, 1.3),
                u * 3.0 + rng.unit() * rng.range(0.5, 3.0),
            )
        }
        _ => (
            rng.unit() * rng.range(1.0, 1.25),
            rng.unit() * rng.range(0.0, 1.5),
        ),
    };
    Ray::new(o + CENTER, (target - o).normalize()).unwrap()
}

#[test]
fn quadtree_matches_every_triangle_on_random_rays() {
    // Brute force over every patch, built independently from the public vertices.
    // Resolutions 6 (levels 6, 3, 2, 1) and 24 (24, 12, 6, 3, 2, 1: odd and uneven sides).
    let mut rng = Rng(7);
    let mut worst = 0.0f64;
    for (n, rays) in [(6, 1500), (24, 400)] {
        let planet = Planet::new(&rough(n, 3)).unwrap();
        let brute = BruteForce::new(&planet);
        let (mut hits, mut misses) = (0, 0);
        for _ in 0..rays {
            let ray = random_ray(&mut rng);
            let got = planet.intersect(&ray, 1e-9, f64::INFINITY).map(|h| h.t);
            let want = brute.nearest(ray.origin(), ray.direction(), 1e-9);
            let same = planet.intersect_every_triangle(&ray, 1e-9, f64::INFINITY);
            assert_eq!(got, same, "N={n} {ray:?}: quadtree vs its own leaves");
            match (got, want) {
                (Some(g), Some(w)) => {
                    let e = (g - w).abs() / (1.0 + w.abs());
                    worst = worst.max(e);
                    assert!(e < 1e-9, "N={n} {ray:?}: {g} vs brute force {w}");
                    hits += 1;
                }
                (None, None) => misses += 1,
                _ => panic!("N={n} {ray:?}: {got:?} vs brute force {want:?}"),
            }
            assert_eq!(
                planet.occludes(&ray, 1e-9, f64::INFINITY),
                got.is_some(),
                "N={n} {ray:?}: occludes disagrees with intersect"
            );
            // A window ending before the hit sees nothing.
            if let Some(g) = got {
                assert!(!planet.occludes(&ray, 1e-9, g * (1.0 - 1e-7)));
            }
        }
        println!("N={n}: {hits} hits, {misses} misses");
        assert!(hits > rays / 4 && misses > rays / 10, "{hits} {misses}");
    }
    println!("worst relative difference in t against brute force: {worst:.2e}");
}

#[test]
fn zero_amplitude_is_the_exact_sphere() {
    let spec = PlanetSpec {
        amplitude: 0.0,
        resolution: 8,
        ..rough(8, 1)
    };
    let planet = Planet::new(&spec).unwrap();
    let sphere = Sphere::new(CENTER, 1.0, Rgb::ONE).unwrap();
    let mut rng = Rng(11);
    let mut worst = 0.0f64;
    for _ in 0..3000 {
        let ray = random_ray(&mut rng);
        let a = planet.intersect(&ray, 0.0, f64::INFINITY);
        let b = sphere.intersect(&ray, 0.0, f64::INFINITY);
        match (a, b) {
            (Some(a), Some(b)) => {
                let e = (a.t - b.t).abs() / (1.0 + b.t);
                worst = worst.max(e);
                assert!(e < 1e-12, "{ray:?}: {} vs sphere {}", a.t, b.t);
                assert!((a.normal - b.normal).length() < 1e-12);
            }
            (None, None) => {}
            _ => panic!("{ray:?}: {a:?} vs sphere {b:?}"),
        }
    }
    println!("amplitude 0: worst relative difference from the sphere {worst:.2e}");
}

#[test]
fn a_sea_above_every_peak_is_the_exact_sphere_at_sea_level() {
    let spec = PlanetSpec {
        sea_level: Some(0.3),
        ..rough(10, 2)
    };
    let planet = Planet::new(&spec).unwrap();
    let sphere = Sphere::new(CENTER, 1.3, Rgb::ONE).unwrap();
    let mut rng = Rng(5);
    for _ in 0..2000 {
        let ray = random_ray(&mut rng);
        let a = planet.intersect(&ray, 0.0, f64::INFINITY).map(|h| h.t);
        let b = sphere.intersect(&ray, 0.0, f64::INFINITY).map(|h| h.t);
        match (a, b) {
            (Some(a), Some(b)) => assert!((a - b).abs() < 1e-12 * (1.0 + b), "{a} vs {b}"),
            (None, None) => {}
            _ => panic!("{ray:?}: {a:?} vs sphere {b:?}"),
        }
    }
}

#[test]
fn rays_from_the_centre_and_a_dense_march_agree_with_the_mesh_radius() {
    // ρ(u) by point location and the patch formula, against (a) the hit of the ray from
    // the centre outward, and (b) the first sign change of |p| − ρ(p/|p|) along random
    // rays, sampled every 2·10⁻³ and bisected.
    let planet = Planet::new(&rough(12, 9)).unwrap();
    let mut rng = Rng(13);
    for _ in 0..2000 {
        let u = rng.unit();
        let ray = Ray::new(CENTER, u).unwrap();
        let t = planet.intersect(&ray, 0.0, f64::INFINITY).unwrap().t;
        let rho = planet.mesh_radius(u);
        assert!((t - rho).abs() < 1e-12, "{u}: ray {t} vs formula {rho}");
    }
    let f = |p: DVec3| (p - CENTER).length() - planet.mesh_radius((p - CENTER).normalize());
    let (mut agree, mut total) = (0, 0);
    for _ in 0..300 {
        let ray = random_ray(&mut rng);
        if f(ray.origin()) <= 0.0 {
            continue;
        }
        let got = planet.intersect(&ray, 0.0, f64::INFINITY).map(|h| h.t);
        let step = 2e-3;
        let mut crossing = None;
        let mut t = 0.0;
        while t < 12.0 {
            if f(ray.at(t + step)) <= 0.0 {
                let (mut lo, mut hi) = (t, t + step);
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    if f(ray.at(mid)) > 0.0 {
                        lo = mid
                    } else {
                        hi = mid
                    }
                }
                crossing = Some(hi);
                break;
            }
            t += step;
        }
        total += 1;
        match (got, crossing) {
            (Some(g), Some(m)) => {
                // The march may step over a thin sliver the exact test sees, never the reverse.
                assert!(g <= m + 1e-9, "{ray:?}: exact {g} after the march's {m}");
                if (g - m).abs() < 1e-9 {
                    agree += 1;
                }
            }
            (None, Some(m)) => panic!("{ray:?}: the march crosses at {m}, the exact test misses"),
            (Some(_), None) | (None, None) => agree += usize::from(got.is_none()),
        }
    }
    println!("dense march: {agree} of {total} rays agree to 1e-9");
    assert!(agree * 100 >= total * 97, "{agree} of {total}");
}

#[test]
fn the_mesh_interpolates_the_fractal() {
    // Vertices carry H exactly; between them the mesh departs from the fractal by detail
    // finer than a cell. Measured here at the resolution of the built-in scenes' planets.
    let spec = PlanetSpec {
        resolution: 128,
        ..rough(128, 4)
    };
    let planet = Planet::new(&spec).unwrap();
    for face in 0..6 {
        for (i, j) in [(0, 0), (5, 77), (128, 128), (64, 3)] {
            let v = planet.vertex(face, i, j).unwrap() - CENTER;
            let u = v.normalize();
            let h = planet.height(u, true);
            assert!((v.length() - (1.0 + h)).abs() < 1e-12);
            assert!((planet.mesh_radius(u) - (1.0 + h)).abs() < 1e-9);
        }
    }
    let mut rng = Rng(17);
    let (mut worst, mut sum) = (0.0f64, 0.0);
    let count = 20000;
    for _ in 0..count {
        let u = rng.unit();
        let e = (planet.mesh_radius(u) - 1.0 - planet.height(u, true)).abs();
        worst = worst.max(e);
        sum += e;
    }
    println!(
        "N=128, amplitude 0.12: mesh vs fractal max {worst:.2e}, mean {:.2e} (scene units, radius 1)",
        sum / count as f64
    );
    // Measured 1.41e−2 and 1.45e−3 (14 Dec): about twice that, not the amplitude itself
    // (0.12), which any mesh of the right sphere would meet.
    assert!(worst < 0.03, "worst {worst:e}");
    assert!(sum / (count as f64) < 3e-3, "mean {:e}", sum / count as f64);
}

#[test]
fn bad_parameters_name_their_field() {
    let base = PlanetSpec::default();
    let cases: Vec<(PlanetSpec, &str)> = vec![
        (
            PlanetSpec {
                radius: 0.0,
                ..base.clone()
            },
            "radius",
        ),
        (
            PlanetSpec {
                radius: f64::NAN,
                ..base.clone()
            },
            "radius",
        ),
        (
            PlanetSpec {
                amplitude: f64::INFINITY,
                ..base.clone()
            },
            "amplitude",
        ),
        (
            PlanetSpec {
                amplitude: 0.4,
                ..base.clone()
            },
            "amplitude",
        ),
        (
            PlanetSpec {
                feature_size: 0.0,
                ..base.clone()
            },
            "feature_size",
        ),
        (
            PlanetSpec {
                feature_size: 1e-320,
                ..base.clone()
            },
            "feature_size",
        ),
        (
            PlanetSpec {
                resolution: 0,
                ..base.clone()
            },
            "resolution",
        ),
        (
            PlanetSpec {
                resolution: 1025,
                ..base.clone()
            },
            "resolution",
        ),
        (
            PlanetSpec {
                sea_level: Some(0.6),
                ..base.clone()
            },
            "sea_level",
        ),
        (
            PlanetSpec {
                ocean: [0.0, 1.5, 0.0],
                ..base.clone()
            },
            "ocean",
        ),
        (
            PlanetSpec {
                snow_blend: -1.0,
                ..base.clone()
            },
            "snow_blend",
        ),
        (
            PlanetSpec {
                snow_slope: 0.0,
                ..base.clone()
            },
            "snow_slope",
        ),
        (
            PlanetSpec {
                center: [0.0, f64::NAN, 0.0],
                ..base.clone()
            },
            "center",
        ),
        (
            PlanetSpec {
                fractal: FractalSpec::Fbm {
                    h: 1.0,
                    lacunarity: 0.5,
                    octaves: 4.0,
                    seed: 0,
                },
                ..base.clone()
            },
            "fractal.lacunarity",
        ),
    ];
    for (spec, field) in cases {
        let e: PlanetError = Planet::new(&spec).unwrap_err();
        assert_eq!(e.field(), field, "{e}");
    }
}

#[test]
fn a_peak_shadows_the_air_behind_it_where_the_plain_sphere_does_not() {
    // V(p), the light visibility that single scattering and the physical sky ask for at
    // points in the air, goes through the scene's objects: behind the highest vertex of
    // the mesh (seen from a light along the local horizontal) the air is dark; with
    // amplitude 0 the same point, above the sphere, is lit.
    let scene = |amplitude: f64| {
        let src = format!(
            "[camera]\nposition = [0, -4, 0]\nlook_at = [0, 0, 0]\n\
             [[object]]\nkind = \"planet\"\nresolution = 32\namplitude = {amplitude}\n\
             feature_size = 0.6\nfractal = {{ kind = \"ridged\", octaves = 5, seed = 2 }}\n"
        );
        aerial_render::scene::Scene::from_toml(&src, "peak.toml").unwrap()
    };
    let planet = Planet::new(&PlanetSpec {
        resolution: 32,
        amplitude: 0.1,
        feature_size: 0.6,
        fractal: FractalSpec::Ridged {
            h: 1.0,
            lacunarity: 2.0,
            octaves: 5.0,
            offset: 1.0,
            gain: 2.0,
            seed: 2,
        },
        ..PlanetSpec::default()
    })
    .unwrap();
    let peak = (0..6)
        .flat_map(|f| (0..=32).flat_map(move |i| (0..=32).map(move |j| (f, i, j))))
        .map(|(f, i, j)| planet.vertex(f, i, j).unwrap())
        .max_by(|a, b| a.length().total_cmp(&b.length()))
        .unwrap();
    let up = peak.normalize();
    let light = up.any_orthonormal_vector();
    let p = peak - 0.01 * light - 0.002 * up;
    assert!(
        p.length() > planet.mesh_radius(p.normalize()),
        "p is in the air"
    );
    assert!(p.length() > 1.0 + 0.05, "p is well above the plain sphere");
    assert!(
        scene(0.1).in_shadow_in_the_air(p, light),
        "the peak shadows p"
    );
    assert!(
        !scene(0.0).in_shadow_in_the_air(p, light),
        "the sphere does not"
    );
    // And a camera ray along the same line meets the peak just past p, where the shadow
    // ray from p does.
    let ray = Ray::new(p - 3.0 * light, light).unwrap();
    let camera = scene(0.1).nearest_hit(&ray).expect("the peak is hit");
    let shadow = planet
        .intersect(&Ray::new(p, light).unwrap(), 0.0, f64::INFINITY)
        .unwrap();
    assert!(shadow.t < 0.05, "{}", shadow.t);
    assert!(
        (camera.t - 3.0 - shadow.t).abs() < 1e-9,
        "{} vs {}",
        camera.t,
        shadow.t
    );
}

#[test]
fn every_planet_key_is_documented_with_its_default() {
    // The `kind = "planet"` table of docs/scene-format.md against `PlanetSpec::default()`.
    common::assert_documented_defaults(
        "### `kind = \"planet\"`",
        toml::Value::try_from(PlanetSpec::default()).unwrap(),
        &["sea_level"],
        13,
        "ridged",
    );
}

/// `Planet::crosses_core`, the quick "this shadow ray meets the ground" answer, against
/// the brute force over every patch and the planet's own intersection: rays whose closest
/// approach to the centre lies from well inside the lowest ground to above the highest
/// peak, from before and after that approach (so from the air, the relief and below it),
/// some from the centre itself and with t_min < 0; on the ridged planet (heights ≥ 0) and
/// on an fBm one with heights below 0 and a sea. Wherever it says the ray meets the
/// ground, both find a hit.
#[test]
fn a_ray_through_the_core_meets_the_ground() {
    let mut rng = Rng(11);
    let seas = PlanetSpec {
        fractal: FractalSpec::Fbm {
            h: 1.0,
            lacunarity: 2.0,
            octaves: 5.0,
            seed: 9,
        },
        amplitude: 0.1,
        sea_level: Some(-0.02),
        ..rough(12, 5)
    };
    for spec in [rough(12, 5), seas] {
        let planet = Planet::new(&spec).unwrap();
        let brute = BruteForce::new(&planet);
        let n = planet.resolution();
        let radii: Vec<f64> = (0..6)
            .flat_map(|f| (0..=n).flat_map(move |j| (0..=n).map(move |i| (f, i, j))))
            .map(|(f, i, j)| (planet.vertex(f, i, j).unwrap() - CENTER).length())
            .collect();
        let lowest = radii.iter().copied().fold(f64::INFINITY, f64::min);
        let highest = radii.iter().copied().fold(0.0, f64::max);
        let (mut claimed, mut hit_unclaimed) = (0, 0);
        for k in 0..3000 {
            // The closest approach: direction u at radius r_c; the ray along d ⊥ u.
            let u = rng.unit();
            let d = rng.unit().cross(u).normalize();
            let r_c = if k % 10 == 0 {
                0.0
            } else {
                rng.range(0.5 * lowest, 1.02 * highest)
            };
            let from = rng.range(-3.0, 1.0);
            let ray = Ray::new(CENTER + u * r_c + d * from, d).unwrap();
            let t_min = if k % 7 == 0 { -0.5 } else { 1e-9 };
            let hit = brute
                .nearest(ray.origin(), ray.direction(), t_min)
                .is_some();
            if planet.crosses_core(&ray, t_min) {
                claimed += 1;
                assert!(
                    hit,
                    "{ray:?} (approach at radius {r_c}, lowest {lowest}) has no hit"
                );
                assert!(
                    planet.intersect(&ray, t_min, f64::INFINITY).is_some(),
                    "{ray:?}: the quadtree finds no hit"
                );
                assert!(
                    r_c < lowest && from < -t_min,
                    "{ray:?} claimed outside the core"
                );
            } else if hit {
                hit_unclaimed += 1;
            }
        }
        assert!(
            claimed > 500 && hit_unclaimed > 200,
            "{claimed} claimed, {hit_unclaimed} others hit"
        );
    }
}
