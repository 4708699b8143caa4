//! The camera: a pinhole renderer that casts the ray of every pixel with the
//! platform's `[camera]` model (the one marking uses), so that a marker drawn
//! at a ground point lands on that point in the image.
//!
//! Each ray meets the ground plane analytically; the region under the hit is
//! one read of the scenario's coarse raster. Walls, obstacles, people and
//! signs are only tested on the pixels inside their screen boxes.

mod scene;
mod texture;

pub(crate) use texture::{terrain_color, to_bytes};

use crate::scenario::{Scenario, Terrain};
use crate::world::World;
use convoi_core::camera::CameraModel;
use image::RgbImage;
use nalgebra::Vector3;
use scene::{Object, View, objects};

/// What the ray through a pixel meets first.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PixelHit {
    /// The ground at this world point.
    Ground(f64, f64),
    /// A wall, obstacle, person or sign.
    Object,
    /// The ceiling of an indoor scenario.
    Ceiling,
    /// The sky.
    Sky,
}

/// The colour of the ground at world point (x, y), before haze.
#[inline]
pub(crate) fn ground_color(s: &Scenario, x: f64, y: f64) -> [f64; 3] {
    ground_color_by(s, x, y, terrain_color)
}

/// The colour of the ground at (x, y) on the top-down map.
pub(crate) fn map_ground_color(s: &Scenario, x: f64, y: f64) -> [f64; 3] {
    ground_color_by(s, x, y, texture::map_color)
}

/// The ground at (x, y): a painted line's colour, or its region's terrain
/// coloured by `terrain` (the camera's texture or the map's flat colour).
#[inline]
fn ground_color_by(
    s: &Scenario,
    x: f64,
    y: f64,
    terrain: impl Fn(Terrain, f64, f64, f64) -> [f64; 3],
) -> [f64; 3] {
    let (region, line) = s.ground.lookup(&s.regions, &s.lines, (x, y));
    if let Some(l) = line {
        let c = s.lines[l].color;
        return [c[0] as f64, c[1] as f64, c[2] as f64];
    }
    match region {
        Some(r) => {
            let r = &s.regions[r];
            terrain(r.terrain, x, y, r.crossing)
        }
        None => texture::VOID,
    }
}

/// Follows one ray: what it meets and its colour.
#[inline]
fn trace(
    s: &Scenario,
    objs: &[Object],
    candidates: &[usize],
    view: &View,
    u: f64,
    d: &Vector3<f64>,
) -> (PixelHit, [f64; 3]) {
    let o = &view.o;
    let ground_t = if d.z < -1e-12 {
        -o.z / d.z
    } else {
        f64::INFINITY
    };
    let mut best_t = ground_t;
    let mut color = None;
    for &i in candidates {
        let ob = &objs[i];
        if u < ob.u0 || u > ob.u1 {
            continue;
        }
        if let Some((t, c)) = ob.hit(s, o, d, best_t) {
            best_t = t;
            color = Some(c);
        }
    }
    if let Some(c) = color {
        return (PixelHit::Object, texture::fog(c, best_t * d.norm()));
    }
    if ground_t.is_finite() {
        let (x, y) = (o.x + ground_t * d.x, o.y + ground_t * d.y);
        let c = ground_color(s, x, y);
        return (PixelHit::Ground(x, y), texture::fog(c, ground_t * d.norm()));
    }
    if let Some(hc) = s.ceiling()
        && d.z > 1e-12
        && o.z < hc
    {
        let t = (hc - o.z) / d.z;
        let (x, y) = (o.x + t * d.x, o.y + t * d.y);
        if s.bounds().contains((x, y)) {
            return (
                PixelHit::Ceiling,
                texture::fog(texture::ceiling(x, y), t * d.norm()),
            );
        }
    }
    (PixelHit::Sky, texture::sky(d.z / d.norm()))
}

/// Most threads one render uses.
const RENDER_THREADS: usize = 2;

/// Renders the rows from `first_row` on into `out` (whole rows of RGB bytes).
fn render_rows(s: &Scenario, objs: &[Object], view: &View, first_row: usize, out: &mut [u8]) {
    let w = view.width as usize;
    let mut row_objs: Vec<usize> = Vec::with_capacity(objs.len());
    let du = view.a.column(0).into_owned();
    for (k, row) in out.chunks_exact_mut(w * 3).enumerate() {
        let vf = (first_row + k) as f64 + 0.5;
        row_objs.clear();
        row_objs.extend(
            objs.iter()
                .enumerate()
                .filter(|(_, o)| o.v0 <= vf && vf <= o.v1)
                .map(|(i, _)| i),
        );
        let mut d = view.ray(0.5, vf);
        for (u, px) in row.chunks_exact_mut(3).enumerate() {
            let (_, c) = trace(s, objs, &row_objs, view, u as f64 + 0.5, &d);
            px.copy_from_slice(&texture::to_bytes(c));
            d += du;
        }
    }
}

impl World {
    /// The camera image now, with the platform's `[camera]` model.
    pub fn render(&self) -> RgbImage {
        self.render_with(&self.camera)
    }

    /// The image `camera` (mounted on the robot, robot frame) would see now:
    /// for benchmarks at other sizes, or other mounts.
    pub fn render_with(&self, camera: &CameraModel) -> RgbImage {
        let view = View::new(camera, self.robot_pose());
        let objs = objects(self, &view);
        let (w, h) = (view.width as usize, view.height as usize);
        let mut buf = vec![0u8; w * h * 3];
        // Bands of rows on up to RENDER_THREADS threads (the image is the
        // same whatever the number: every pixel is computed on its own).
        let threads = std::thread::available_parallelism()
            .map_or(1, |n| n.get())
            .clamp(1, RENDER_THREADS);
        let band_rows = h.div_ceil(threads).max(1);
        let s = self.scenario();
        if threads == 1 || h < 2 * threads {
            render_rows(s, &objs, &view, 0, &mut buf);
        } else {
            std::thread::scope(|scope| {
                for (i, band) in buf.chunks_mut(band_rows * w * 3).enumerate() {
                    let (objs, view) = (&objs, &view);
                    scope.spawn(move || render_rows(s, objs, view, i * band_rows, band));
                }
            });
        }
        // The buffer has exactly w × h × 3 bytes.
        RgbImage::from_raw(view.width, view.height, buf)
            .unwrap_or_else(|| RgbImage::new(view.width, view.height))
    }

    /// What the platform camera sees at continuous pixel (u, v) now.
    pub fn pixel_hit(&self, u: f64, v: f64) -> PixelHit {
        let view = View::new(&self.camera, self.robot_pose());
        let objs = objects(self, &view);
        let all: Vec<usize> = (0..objs.len()).collect();
        trace(self.scenario(), &objs, &all, &view, u, &view.ray(u, v)).0
    }

    /// Ground-truth stand-in for CLIP's paved-patch check: whether the
    /// platform camera's pixel (u, v) shows paved ground (indoor floor,
    /// sidewalk, crosswalk) now; `None` when it does not show ground at all.
    pub fn is_paved_pixel(&self, u: f64, v: f64) -> Option<bool> {
        match self.pixel_hit(u, v) {
            PixelHit::Ground(x, y) => Some(
                self.scenario()
                    .terrain_at(x, y)
                    .is_some_and(|t| t.is_paved()),
            ),
            _ => None,
        }
    }

    /// The fraction of paved ground among the ground pixels of the `size`×`size`
    /// patch centred on (u, v), sampled on a 16 × 16 grid; `None` when the
    /// patch shows no ground (the n_pat patch check of section IV-E).
    pub fn paved_fraction(&self, u: f64, v: f64, size: f64) -> Option<f64> {
        let view = View::new(&self.camera, self.robot_pose());
        let objs = objects(self, &view);
        let all: Vec<usize> = (0..objs.len()).collect();
        let s = self.scenario();
        let (mut ground, mut paved) = (0usize, 0usize);
        const N: usize = 16;
        for j in 0..N {
            for i in 0..N {
                let pu = u + size * ((i as f64 + 0.5) / N as f64 - 0.5);
                let pv = v + size * ((j as f64 + 0.5) / N as f64 - 0.5);
                if !(pu >= 0.0 && pv >= 0.0 && pu < view.width as f64 && pv < view.height as f64) {
                    continue;
                }
                if let (PixelHit::Ground(x, y), _) =
                    trace(s, &objs, &all, &view, pu, &view.ray(pu, pv))
                {
                    ground += 1;
                    if s.terrain_at(x, y).is_some_and(|t| t.is_paved()) {
                        paved += 1;
                    }
                }
            }
        }
        (ground > 0).then(|| paved as f64 / ground as f64)
    }
}
