//! Fractal terrain at 2048² samples: build time, and ns per camera ray (`intersect`) and per
//! shadow ray (`occludes`) through the min–max quadtree, against a per-cell DDA (the grid
//! walked cell by cell along the ray, clipped to the terrain's bounding box, both triangles
//! tested in each cell) on the same rays.
//!
//! Each ray benchmark runs over a batch of `BATCH` rays; criterion's throughput line gives
//! rays per second, so ns per ray = 10⁹ / throughput.
//!
//! `cargo bench -p aerial-render --bench terrain`

use aerial::{DVec3, Ray};
use aerial_render::shapes::Shape;
use aerial_render::shapes::terrain::{Terrain, TerrainSpec};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Instant;

const RESOLUTION: usize = 2048;
/// Camera rays: a 256 × 256 image.
const SIDE: usize = 256;
const BATCH: usize = SIDE * SIDE;

fn spec() -> TerrainSpec {
    TerrainSpec {
        resolution: RESOLUTION,
        ..TerrainSpec::default()
    }
}

/// A pinhole camera over the south-west corner, 30 units up, looking north-east and
/// slightly down with a 60° field of view: ground near and far, and some sky.
fn camera_rays(terrain: &Terrain) -> Vec<Ray> {
    let (lo, hi) = terrain.bounds();
    let eye = DVec3::new(lo.x - 10.0, lo.y - 10.0, hi.z + 10.0);
    let look = DVec3::new(0.5 * (lo.x + hi.x), 0.5 * (lo.y + hi.y), lo.z);
    let forward = (look - eye).normalize();
    let right = forward.cross(DVec3::Z).normalize();
    let up = right.cross(forward);
    let half = (30f64).to_radians().tan();
    (0..BATCH)
        .map(|k| {
            let (px, py) = ((k % SIDE) as f64, (k / SIDE) as f64);
            let sx = (2.0 * (px + 0.5) / SIDE as f64 - 1.0) * half;
            let sy = (1.0 - 2.0 * (py + 0.5) / SIDE as f64) * half + 0.15;
            Ray::new(eye, forward + sx * right + sy * up).unwrap()
        })
        .collect()
}

/// Shadow rays from the camera rays' hit points toward a sun 25° above the horizon, behind the camera.
fn shadow_rays(terrain: &Terrain, camera: &[Ray]) -> Vec<Ray> {
    let az = 200f64.to_radians();
    let el = 25f64.to_radians();
    let sun = DVec3::new(az.cos() * el.cos(), az.sin() * el.cos(), el.sin());
    camera
        .iter()
        .filter_map(|r| terrain.intersect(r, 0.0, f64::INFINITY))
        .map(|h| Ray::new(h.point + 1e-4 * h.normal, sun).unwrap())
        .collect()
}

/// The baseline: Amanatides–Woo through the cells, in grid space, over a copy of the
/// heights (so it reads the same data as the quadtree).
struct Dda {
    n: usize,
    x0: f64,
    y0: f64,
    inv_dx: f64,
    inv_dy: f64,
    /// Row-major heights (world z).
    h: Vec<f64>,
    zmin: f64,
    zmax: f64,
}

impl Dda {
    fn new(terrain: &Terrain) -> Self {
        let n = terrain.resolution();
        let v00 = terrain.vertex(0, 0).unwrap();
        let v11 = terrain.vertex(1, 1).unwrap();
        let mut h = Vec::with_capacity(n * n);
        for j in 0..n {
            for i in 0..n {
                h.push(terrain.vertex(i, j).unwrap().z);
            }
        }
        let (lo, hi) = terrain.bounds();
        Self {
            n,
            x0: v00.x,
            y0: v00.y,
            inv_dx: 1.0 / (v11.x - v00.x),
            inv_dy: 1.0 / (v11.y - v00.y),
            h,
            zmin: lo.z,
            zmax: hi.z,
        }
    }

    fn trace(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<f64> {
        let (o, d) = (ray.origin(), ray.direction());
        let o = [
            (o.x - self.x0) * self.inv_dx,
            (o.y - self.y0) * self.inv_dy,
            o.z,
        ];
        let d = [d.x * self.inv_dx, d.y * self.inv_dy, d.z];
        let last = (self.n - 1) as f64;
        let (mut t0, mut t1) = (t_min.max(0.0), t_max);
        for (axis, (lo, hi)) in [(0.0, last), (0.0, last), (self.zmin, self.zmax)]
            .into_iter()
            .enumerate()
        {
            if d[axis] == 0.0 {
                if o[axis] < lo || o[axis] > hi {
                    return None;
                }
            } else {
                let (a, b) = ((lo - o[axis]) / d[axis], (hi - o[axis]) / d[axis]);
                t0 = t0.max(a.min(b));
                t1 = t1.min(a.max(b));
            }
        }
        if t0 > t1 {
            return None;
        }
        let cell = |axis: usize| {
            ((o[axis] + t0 * d[axis]).floor().max(0.0) as usize).min(self.n - 2) as isize
        };
        let (mut i, mut j) = (cell(0), cell(1));
        let step = [d[0].signum() as isize, d[1].signum() as isize];
        let next = |axis: usize, c: isize| {
            if d[axis] == 0.0 {
                f64::INFINITY
            } else {
                let edge = if d[axis] > 0.0 { c + 1 } else { c } as f64;
                (edge - o[axis]) / d[axis]
            }
        };
        let delta = [1.0 / d[0].abs(), 1.0 / d[1].abs()];
        let (mut tx, mut ty) = (next(0, i), next(1, j));
        loop {
            if let Some(t) = self.cell(&o, &d, i as usize, j as usize, t_min, t_max) {
                return Some(t);
            }
            let t_cross = tx.min(ty);
            if tx < ty {
                i += step[0];
                tx += delta[0];
            } else {
                j += step[1];
                ty += delta[1];
            }
            let inside =
                (0..self.n as isize - 1).contains(&i) && (0..self.n as isize - 1).contains(&j);
            if !inside || t_cross > t1 {
                return None;
            }
        }
    }

    fn cell(
        &self,
        o: &[f64; 3],
        d: &[f64; 3],
        i: usize,
        j: usize,
        t_min: f64,
        t_max: f64,
    ) -> Option<f64> {
        let n = self.n;
        let (h00, h10, h01, h11) = (
            self.h[j * n + i],
            self.h[j * n + i + 1],
            self.h[(j + 1) * n + i],
            self.h[(j + 1) * n + i + 1],
        );
        let (a0, b0) = (o[0] - i as f64, o[1] - j as f64);
        let mut best: Option<f64> = None;
        for upper in [false, true] {
            let (pa, pb) = if upper {
                (h11 - h01, h01 - h00)
            } else {
                (h10 - h00, h11 - h10)
            };
            let f1 = d[2] - pa * d[0] - pb * d[1];
            let t = -(o[2] - h00 - pa * a0 - pb * b0) / f1;
            if !(t > t_min && t < best.unwrap_or(t_max)) {
                continue;
            }
            let (a, b) = (a0 + t * d[0], b0 + t * d[1]);
            const E: f64 = 1e-10;
            let inside = if upper {
                a >= -E && b <= 1.0 + E && a <= b + E
            } else {
                b >= -E && a <= 1.0 + E && b <= a + E
            };
            if inside {
                best = Some(t);
            }
        }
        best
    }
}

fn bench(c: &mut Criterion) {
    let started = Instant::now();
    let terrain = Terrain::new(&spec()).unwrap();
    eprintln!(
        "terrain {RESOLUTION}²: built once in {:.2?}",
        started.elapsed()
    );
    let camera = camera_rays(&terrain);
    let shadows = shadow_rays(&terrain, &camera);
    let dda = Dda::new(&terrain);

    // The baseline must answer the same question.
    let mut camera_hits = 0;
    for r in &camera {
        let q = terrain.intersect(r, 0.0, f64::INFINITY).map(|h| h.t);
        let b = dda.trace(r, 0.0, f64::INFINITY);
        assert_eq!(q.is_some(), b.is_some(), "{r:?}");
        if let (Some(q), Some(b)) = (q, b) {
            assert!((q - b).abs() <= 1e-9 * q, "{q} vs {b}");
            camera_hits += 1;
        }
    }
    let shadowed = shadows
        .iter()
        .filter(|r| terrain.occludes(r, 1e-6, f64::INFINITY))
        .count();
    assert_eq!(
        shadowed,
        shadows
            .iter()
            .filter(|r| dda.trace(r, 1e-6, f64::INFINITY).is_some())
            .count()
    );
    eprintln!(
        "camera rays: {BATCH}, {camera_hits} hit; shadow rays: {}, {shadowed} occluded",
        shadows.len()
    );

    let mut group = c.benchmark_group("terrain_build");
    group.sample_size(10);
    group.bench_function("2048", |b| {
        b.iter(|| Terrain::new(black_box(&spec())).unwrap())
    });
    group.finish();

    let mut group = c.benchmark_group("terrain_camera");
    group.sample_size(30);
    group.throughput(Throughput::Elements(camera.len() as u64));
    group.bench_function("quadtree", |b| {
        b.iter(|| {
            camera
                .iter()
                .filter_map(|r| terrain.intersect(black_box(r), 0.0, f64::INFINITY))
                .map(|h| h.t)
                .sum::<f64>()
        })
    });
    group.bench_function("dda", |b| {
        b.iter(|| {
            camera
                .iter()
                .filter_map(|r| dda.trace(black_box(r), 0.0, f64::INFINITY))
                .sum::<f64>()
        })
    });
    group.finish();

    let mut group = c.benchmark_group("terrain_shadow");
    group.sample_size(30);
    group.throughput(Throughput::Elements(shadows.len() as u64));
    group.bench_function("quadtree", |b| {
        b.iter(|| {
            shadows
                .iter()
                .filter(|r| terrain.occludes(black_box(r), 1e-6, f64::INFINITY))
                .count()
        })
    });
    group.bench_function("dda", |b| {
        b.iter(|| {
            shadows
                .iter()
                .filter(|r| dda.trace(black_box(r), 1e-6, f64::INFINITY).is_some())
                .count()
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
