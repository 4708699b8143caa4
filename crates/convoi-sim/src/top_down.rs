//! The top-down map: terrain, painted lines, walls, obstacles, people, signs,
//! the reference route, start, goal and the robot. [`MapView`] maps world
//! points to its pixels, so callers can draw their own paths on it.

use crate::camera::map_ground_color;
use crate::geometry::{P2, point_segment_distance};
use crate::scenario::{Arrow, Scenario};
use crate::world::World;
use image::{Rgb, RgbImage};

/// Margin around the scenario's bounds, metres.
const MARGIN: f64 = 1.0;
/// Largest map side, pixels.
const MAX_SIDE: f64 = 4096.0;

/// How world points map to the pixels of a top-down map (x right, y up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapView {
    /// World x at the left edge, metres.
    pub x0: f64,
    /// World y at the top edge, metres.
    pub y1: f64,
    /// Pixels per metre.
    pub px_per_m: f64,
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
}

impl MapView {
    /// The view of `scenario` at (about) `px_per_m`, shrunk if the map would be huge.
    pub fn of(scenario: &Scenario, px_per_m: f64) -> MapView {
        let b = scenario.bounds().grown(MARGIN);
        let (w, h) = (b.max.0 - b.min.0, b.max.1 - b.min.1);
        let ppm = if px_per_m.is_finite() && px_per_m > 0.0 {
            px_per_m
        } else {
            40.0
        };
        let ppm = ppm.min(MAX_SIDE / w.max(h)).max(1.0);
        MapView {
            x0: b.min.0,
            y1: b.max.1,
            px_per_m: ppm,
            width: (w * ppm).ceil().max(1.0) as u32,
            height: (h * ppm).ceil().max(1.0) as u32,
        }
    }

    /// Pixel (continuous) of world point (x, y).
    pub fn to_pixel(&self, x: f64, y: f64) -> (f64, f64) {
        ((x - self.x0) * self.px_per_m, (self.y1 - y) * self.px_per_m)
    }

    /// World point at the centre of pixel (i, j).
    pub fn to_world(&self, i: u32, j: u32) -> (f64, f64) {
        (
            self.x0 + (i as f64 + 0.5) / self.px_per_m,
            self.y1 - (j as f64 + 0.5) / self.px_per_m,
        )
    }
}

/// Paints every pixel whose centre is within `radius` pixels of the segment a–b.
pub fn draw_thick_line(img: &mut RgbImage, a: (f64, f64), b: (f64, f64), radius: f64, c: [u8; 3]) {
    let (w, h) = (img.width() as f64, img.height() as f64);
    let x0 = (a.0.min(b.0) - radius).floor().max(0.0) as u32;
    let x1 = (a.0.max(b.0) + radius).ceil().min(w - 1.0).max(0.0) as u32;
    let y0 = (a.1.min(b.1) - radius).floor().max(0.0) as u32;
    let y1 = (a.1.max(b.1) + radius).ceil().min(h - 1.0).max(0.0) as u32;
    for j in y0..=y1 {
        for i in x0..=x1 {
            let p = (i as f64 + 0.5, j as f64 + 0.5);
            if point_segment_distance(p, a, b) <= radius
                && let Some(px) = img.get_pixel_mut_checked(i, j)
            {
                *px = Rgb(c);
            }
        }
    }
}

/// Draws a world-frame polyline on a map.
pub fn draw_path(img: &mut RgbImage, view: &MapView, path: &[P2], radius_px: f64, c: [u8; 3]) {
    for w in path.windows(2) {
        draw_thick_line(
            img,
            view.to_pixel(w[0].0, w[0].1),
            view.to_pixel(w[1].0, w[1].1),
            radius_px,
            c,
        );
    }
}

/// Fills a disc of `r` pixels; `ring`: only its outline, `r/4` thick.
pub fn draw_disc(img: &mut RgbImage, centre: (f64, f64), r: f64, c: [u8; 3], ring: bool) {
    let (w, h) = (img.width() as f64, img.height() as f64);
    let x0 = (centre.0 - r).floor().max(0.0) as u32;
    let x1 = (centre.0 + r).ceil().min(w - 1.0).max(0.0) as u32;
    let y0 = (centre.1 - r).floor().max(0.0) as u32;
    let y1 = (centre.1 + r).ceil().min(h - 1.0).max(0.0) as u32;
    let inner = if ring { r - (r / 4.0).max(1.5) } else { -1.0 };
    for j in y0..=y1 {
        for i in x0..=x1 {
            let d = (i as f64 + 0.5 - centre.0).hypot(j as f64 + 0.5 - centre.1);
            if d <= r
                && d >= inner
                && let Some(px) = img.get_pixel_mut_checked(i, j)
            {
                *px = Rgb(c);
            }
        }
    }
}

fn shade(c: [u8; 3], f: f64) -> [u8; 3] {
    c.map(|v| (v as f64 * f).clamp(0.0, 255.0) as u8)
}

impl World {
    /// The map of the world now at `px_per_m`: terrain, lines, walls, obstacles,
    /// people, signs, the reference route (red), the start (blue), the goal
    /// (green) and the robot (black outline with its heading).
    pub fn render_top_down(&self, px_per_m: f64) -> RgbImage {
        let s = self.scenario();
        let view = MapView::of(s, px_per_m);
        let mut img = RgbImage::from_fn(view.width, view.height, |i, j| {
            let (x, y) = view.to_world(i, j);
            Rgb(crate::camera::to_bytes(map_ground_color(s, x, y)))
        });
        let ppm = view.px_per_m;
        for o in s.obstacles() {
            let bb = o.polygon.bbox();
            let (a, b) = (
                view.to_pixel(bb.min.0, bb.max.1),
                view.to_pixel(bb.max.0, bb.min.1),
            );
            for j in a.1.floor().max(0.0) as u32..(b.1.ceil() as u32).min(view.height) {
                for i in a.0.floor().max(0.0) as u32..(b.0.ceil() as u32).min(view.width) {
                    let (x, y) = view.to_world(i, j);
                    if o.polygon.contains((x, y)) {
                        let c = if o.stripes && (((x + y) / 0.25).floor() as i64).rem_euclid(2) == 0
                        {
                            [205, 35, 30]
                        } else if o.stripes {
                            [242, 242, 238]
                        } else {
                            shade(o.color, 0.8)
                        };
                        img.put_pixel(i, j, Rgb(c));
                    }
                }
            }
            let pts = o.polygon.points();
            let mut closed = pts.to_vec();
            if let Some(&f) = pts.first() {
                closed.push(f);
            }
            draw_path(&mut img, &view, &closed, 1.0, [40, 36, 32]);
        }
        for w in s.walls() {
            draw_path(
                &mut img,
                &view,
                &w.points,
                (0.06 * ppm).max(1.5),
                [45, 45, 50],
            );
        }
        for sign in s.signs() {
            let (sf, cf) = sign.facing.sin_cos();
            let right = (-sf, cf);
            let hw = 0.5 * sign.width;
            let p = sign.position;
            let a = view.to_pixel(p.0 - right.0 * hw, p.1 - right.1 * hw);
            let b = view.to_pixel(p.0 + right.0 * hw, p.1 + right.1 * hw);
            draw_thick_line(&mut img, a, b, (0.06 * ppm).max(2.0), [246, 134, 18]);
            // The arrow, in front of the panel, pointing where the sign says.
            let dir = match sign.arrow {
                Arrow::Right => right,
                Arrow::Left => (-right.0, -right.1),
            };
            let base = (p.0 + cf * 0.4, p.1 + sf * 0.4);
            let tip = (base.0 + dir.0 * 0.6, base.1 + dir.1 * 0.6);
            let tail = (base.0 - dir.0 * 0.3, base.1 - dir.1 * 0.3);
            let r = (0.04 * ppm).max(1.5);
            draw_thick_line(
                &mut img,
                view.to_pixel(tail.0, tail.1),
                view.to_pixel(tip.0, tip.1),
                r,
                [20, 20, 20],
            );
            for side in [1.0, -1.0] {
                let barb = (
                    tip.0 - dir.0 * 0.25 + side * dir.1 * 0.18,
                    tip.1 - dir.1 * 0.25 - side * dir.0 * 0.18,
                );
                draw_thick_line(
                    &mut img,
                    view.to_pixel(tip.0, tip.1),
                    view.to_pixel(barb.0, barb.1),
                    r,
                    [20, 20, 20],
                );
            }
        }
        draw_path(
            &mut img,
            &view,
            s.reference_route(),
            (0.05 * ppm).max(1.5),
            [220, 30, 40],
        );
        for p in self.people() {
            let c = view.to_pixel(p.position.0, p.position.1);
            draw_disc(&mut img, c, p.radius * ppm, p.color, false);
            draw_disc(&mut img, c, p.radius * ppm, [25, 25, 25], true);
        }
        let st = s.start();
        let c = view.to_pixel(st.x, st.y);
        draw_disc(&mut img, c, (0.15 * ppm).max(3.0), [40, 90, 220], false);
        let g = s.goal();
        let gc = view.to_pixel(g.0, g.1);
        draw_disc(&mut img, gc, (0.3 * ppm).max(4.0), [20, 170, 60], true);
        draw_disc(&mut img, gc, (0.1 * ppm).max(2.0), [20, 170, 60], false);
        let rp = self.robot_pose();
        let rc = view.to_pixel(rp.x, rp.y);
        let rr = self.robot_radius() * ppm;
        draw_disc(&mut img, rc, rr.max(3.0), [15, 15, 15], true);
        let nose = view.to_pixel(
            rp.x + rp.yaw.cos() * self.robot_radius() * 1.6,
            rp.y + rp.yaw.sin() * self.robot_radius() * 1.6,
        );
        draw_thick_line(&mut img, rc, nose, (0.03 * ppm).max(1.0), [15, 15, 15]);
        img
    }
}
