//! One camera view of the world: the pixel-ray matrix, and every visible
//! vertical thing (wall and obstacle faces, obstacle tops, people, signs) with
//! the screen box it covers, so that each pixel only tests what can be there.

use crate::geometry::P2;
use crate::scenario::{Arrow, Scenario};
use crate::world::World;
use convoi_core::camera::CameraModel;
use convoi_core::frames::Pose2;
use nalgebra::{Matrix3, Rotation3, Vector3};

/// Things closer than this to the camera plane are clipped, metres.
const NEAR: f64 = 0.02;
/// The sun, horizontal part (unit): lights vertical faces.
const LIGHT: P2 = (0.573, 0.819);

/// What a piece of the scene is.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Shape {
    /// A vertical rectangle over the segment a–b from z0 to z1.
    Quad {
        a: P2,
        b: P2,
        z0: f64,
        z1: f64,
        /// Unit normal (either side).
        n: P2,
        len: f64,
        style: QuadStyle,
    },
    /// The flat top of `obstacle[i]` at height z.
    Top { obstacle: usize, z: f64 },
    /// A person: a body cylinder and a narrower head.
    Person {
        c: P2,
        r: f64,
        h: f64,
        color: [u8; 3],
    },
}

/// How a quad is coloured.
#[derive(Debug, Clone, Copy)]
pub(crate) enum QuadStyle {
    /// A wall: base colour, a dark skirting board, panel seams.
    Wall { color: [u8; 3], arc0: f64 },
    /// An obstacle side: plain, or red-and-white barricade stripes.
    Obstacle {
        color: [u8; 3],
        stripes: bool,
        arc0: f64,
    },
    /// A detour sign panel; `right`: the arrow points to the right of someone facing it.
    Sign { facing: P2, right: bool },
}

/// A shape and the screen box it covers.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Object {
    pub shape: Shape,
    pub u0: f64,
    pub u1: f64,
    pub v0: f64,
    pub v1: f64,
}

/// A camera at one robot pose.
pub(crate) struct View {
    pub width: u32,
    pub height: u32,
    /// Camera centre, world frame.
    pub o: Vector3<f64>,
    /// (u, v, 1) → world ray direction (not normalised).
    pub a: Matrix3<f64>,
    /// World → optical rotation and translation.
    m: Matrix3<f64>,
    t: Vector3<f64>,
    k: (f64, f64, f64, f64),
}

impl View {
    pub fn new(camera: &CameraModel, robot: Pose2) -> View {
        let (r, t) = camera.robot_to_optical();
        let rz = *Rotation3::from_axis_angle(&Vector3::z_axis(), robot.yaw).matrix();
        let trans = Vector3::new(robot.x, robot.y, 0.0);
        let m = r * rz.transpose();
        let tw = t - m * trans;
        let k = &camera.intrinsics;
        let kinv = Matrix3::new(
            1.0 / k.fx,
            0.0,
            -k.cx / k.fx,
            0.0,
            1.0 / k.fy,
            -k.cy / k.fy,
            0.0,
            0.0,
            1.0,
        );
        View {
            width: k.width,
            height: k.height,
            o: rz * camera.position + trans,
            a: m.transpose() * kinv,
            m,
            t: tw,
            k: (k.fx, k.fy, k.cx, k.cy),
        }
    }

    /// The world direction of the ray through continuous pixel (u, v).
    #[inline]
    pub fn ray(&self, u: f64, v: f64) -> Vector3<f64> {
        self.a * Vector3::new(u, v, 1.0)
    }

    fn to_optical(&self, p: [f64; 3]) -> Vector3<f64> {
        self.m * Vector3::new(p[0], p[1], p[2]) + self.t
    }

    fn pixel(&self, c: &Vector3<f64>) -> (f64, f64) {
        let (fx, fy, cx, cy) = self.k;
        (fx * c.x / c.z + cx, fy * c.y / c.z + cy)
    }

    /// The screen box of the polytope with these vertices and edges, clipped
    /// to the part in front of the camera; `None` when none of it is on screen.
    fn screen_box(&self, verts: &[[f64; 3]], edges: &[(usize, usize)]) -> Option<[f64; 4]> {
        let c: Vec<Vector3<f64>> = verts.iter().map(|&p| self.to_optical(p)).collect();
        let mut b = [
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        let mut add = |p: (f64, f64)| {
            b[0] = b[0].min(p.0);
            b[1] = b[1].max(p.0);
            b[2] = b[2].min(p.1);
            b[3] = b[3].max(p.1);
        };
        for &(i, j) in edges {
            let (p, q) = (c[i], c[j]);
            match (p.z >= NEAR, q.z >= NEAR) {
                (true, true) => {
                    add(self.pixel(&p));
                    add(self.pixel(&q));
                }
                (true, false) | (false, true) => {
                    let s = (NEAR - p.z) / (q.z - p.z);
                    let cut = p + (q - p) * s;
                    add(self.pixel(&cut));
                    add(self.pixel(if p.z >= NEAR { &p } else { &q }));
                }
                (false, false) => {}
            }
        }
        let (w, h) = (self.width as f64, self.height as f64);
        if b[0].partial_cmp(&b[1]).is_none_or(|o| o.is_gt())
            || b[1] < -1.0
            || b[0] > w + 1.0
            || b[3] < -1.0
            || b[2] > h + 1.0
        {
            return None;
        }
        Some([b[0] - 1.0, b[1] + 1.0, b[2] - 1.0, b[3] + 1.0])
    }
}

const QUAD_EDGES: [(usize, usize); 4] = [(0, 1), (1, 2), (2, 3), (3, 0)];
const BOX_EDGES: [(usize, usize); 12] = [
    (0, 1),
    (1, 2),
    (2, 3),
    (3, 0),
    (4, 5),
    (5, 6),
    (6, 7),
    (7, 4),
    (0, 4),
    (1, 5),
    (2, 6),
    (3, 7),
];

fn quad(a: P2, b: P2, z0: f64, z1: f64, style: QuadStyle) -> Option<(Shape, [[f64; 3]; 4])> {
    let (ex, ey) = (b.0 - a.0, b.1 - a.1);
    let len = ex.hypot(ey);
    if len < 1e-9 {
        return None;
    }
    let shape = Shape::Quad {
        a,
        b,
        z0,
        z1,
        n: (ey / len, -ex / len),
        len,
        style,
    };
    Some((
        shape,
        [
            [a.0, a.1, z0],
            [b.0, b.1, z0],
            [b.0, b.1, z1],
            [a.0, a.1, z1],
        ],
    ))
}

/// Everything visible from `view` in `world`.
pub(crate) fn objects(world: &World, view: &View) -> Vec<Object> {
    let s: &Scenario = world.scenario();
    let mut out = Vec::new();
    let mut push = |shape: Shape, b: Option<[f64; 4]>| {
        if let Some([u0, u1, v0, v1]) = b {
            out.push(Object {
                shape,
                u0,
                u1,
                v0,
                v1,
            });
        }
    };
    for w in s.walls() {
        let mut arc = 0.0;
        for seg in w.points.windows(2) {
            let style = QuadStyle::Wall {
                color: w.color,
                arc0: arc,
            };
            if let Some((shape, v)) = quad(seg[0], seg[1], 0.0, w.height, style) {
                push(shape, view.screen_box(&v, &QUAD_EDGES));
            }
            arc += (seg[1].0 - seg[0].0).hypot(seg[1].1 - seg[0].1);
        }
    }
    for (i, o) in s.obstacles().iter().enumerate() {
        let mut arc = 0.0;
        for (a, b) in o.polygon.edges() {
            let style = QuadStyle::Obstacle {
                color: o.color,
                stripes: o.stripes,
                arc0: arc,
            };
            if let Some((shape, v)) = quad(a, b, 0.0, o.height, style) {
                push(shape, view.screen_box(&v, &QUAD_EDGES));
            }
            arc += (b.0 - a.0).hypot(b.1 - a.1);
        }
        if view.o.z > o.height {
            let verts: Vec<[f64; 3]> = o
                .polygon
                .points()
                .iter()
                .map(|p| [p.0, p.1, o.height])
                .collect();
            let n = verts.len();
            let edges: Vec<(usize, usize)> = (0..n).map(|k| (k, (k + 1) % n)).collect();
            push(
                Shape::Top {
                    obstacle: i,
                    z: o.height,
                },
                view.screen_box(&verts, &edges),
            );
        }
    }
    for p in world.people() {
        let (c, r, h) = (p.position, p.radius, p.height);
        let verts = [
            [c.0 - r, c.1 - r, 0.0],
            [c.0 + r, c.1 - r, 0.0],
            [c.0 + r, c.1 + r, 0.0],
            [c.0 - r, c.1 + r, 0.0],
            [c.0 - r, c.1 - r, h],
            [c.0 + r, c.1 - r, h],
            [c.0 + r, c.1 + r, h],
            [c.0 - r, c.1 + r, h],
        ];
        push(
            Shape::Person {
                c,
                r,
                h,
                color: p.color,
            },
            view.screen_box(&verts, &BOX_EDGES),
        );
    }
    for sign in s.signs() {
        let (sf, cf) = sign.facing.sin_cos();
        // Seen from the front, the viewer's right is (−sin φ, cos φ).
        let right = (-sf, cf);
        let hw = 0.5 * sign.width;
        let a = (
            sign.position.0 - right.0 * hw,
            sign.position.1 - right.1 * hw,
        );
        let b = (
            sign.position.0 + right.0 * hw,
            sign.position.1 + right.1 * hw,
        );
        let style = QuadStyle::Sign {
            facing: (cf, sf),
            right: sign.arrow == Arrow::Right,
        };
        if let Some((shape, v)) = quad(a, b, sign.bottom, sign.bottom + sign.height, style) {
            push(shape, view.screen_box(&v, &QUAD_EDGES));
        }
    }
    out
}

/// A lit vertical surface: 0.24 (turned away from the sun) to 1.
#[inline]
fn lambert(n: P2, d: &Vector3<f64>) -> f64 {
    // Face the normal towards the viewer.
    let s = if n.0 * d.x + n.1 * d.y > 0.0 {
        -1.0
    } else {
        1.0
    };
    0.74 + 0.26 * s * (n.0 * LIGHT.0 + n.1 * LIGHT.1)
}

#[inline]
fn scale(c: [u8; 3], f: f64) -> [f64; 3] {
    [c[0] as f64 * f, c[1] as f64 * f, c[2] as f64 * f]
}

#[inline]
fn cylinder(c: P2, r: f64, o: &Vector3<f64>, d: &Vector3<f64>, max_t: f64) -> Option<(f64, P2)> {
    let (ox, oy) = (o.x - c.0, o.y - c.1);
    let a = d.x * d.x + d.y * d.y;
    let b = ox * d.x + oy * d.y;
    let cc = ox * ox + oy * oy - r * r;
    let disc = b * b - a * cc;
    if a < 1e-12 || disc < 0.0 {
        return None;
    }
    let t = (-b - disc.sqrt()) / a;
    if t <= 1e-6 || t >= max_t {
        return None;
    }
    Some((t, ((ox + t * d.x) / r, (oy + t * d.y) / r)))
}

impl Object {
    /// The nearest hit of the ray `o + t·d` closer than `max_t`, with its colour.
    #[inline]
    pub fn hit(
        &self,
        s: &Scenario,
        o: &Vector3<f64>,
        d: &Vector3<f64>,
        max_t: f64,
    ) -> Option<(f64, [f64; 3])> {
        match self.shape {
            Shape::Quad {
                a,
                b,
                z0,
                z1,
                n,
                len,
                style,
            } => {
                let e = (b.0 - a.0, b.1 - a.1);
                let denom = d.x * e.1 - d.y * e.0;
                if denom.abs() < 1e-12 {
                    return None;
                }
                let w = (a.0 - o.x, a.1 - o.y);
                let t = (w.0 * e.1 - w.1 * e.0) / denom;
                if !(t > 1e-6 && t < max_t) {
                    return None;
                }
                let u = (w.0 * d.y - w.1 * d.x) / denom;
                if !(0.0..=1.0).contains(&u) {
                    return None;
                }
                let z = o.z + t * d.z;
                if z < z0 || z > z1 {
                    return None;
                }
                let color = match style {
                    QuadStyle::Wall { color, arc0 } => {
                        let mut f = lambert(n, d);
                        if z < 0.1 {
                            f *= 0.6;
                        }
                        if (arc0 + u * len).rem_euclid(2.5) < 0.02 {
                            f *= 0.82;
                        }
                        scale(color, f)
                    }
                    QuadStyle::Obstacle {
                        color,
                        stripes,
                        arc0,
                    } => {
                        let f = lambert(n, d);
                        if stripes && z > 0.12 {
                            let k = ((arc0 + u * len + z) / 0.25).floor() as i64;
                            if k.rem_euclid(2) == 0 {
                                scale([205, 35, 30], f)
                            } else {
                                scale([242, 242, 238], f)
                            }
                        } else {
                            scale(color, f)
                        }
                    }
                    QuadStyle::Sign { facing, right } => {
                        if facing.0 * d.x + facing.1 * d.y >= 0.0 {
                            // The back of the panel.
                            scale([150, 150, 150], lambert(n, d))
                        } else {
                            let sx = 2.0 * u - 1.0;
                            let sz = 2.0 * (z - z0) / (z1 - z0) - 1.0;
                            sign_face(if right { sx } else { -sx }, sz)
                        }
                    }
                };
                Some((t, color))
            }
            Shape::Top { obstacle, z } => {
                if d.z >= -1e-12 {
                    return None;
                }
                let t = (z - o.z) / d.z;
                if !(t > 1e-6 && t < max_t) {
                    return None;
                }
                let ob = &s.obstacles()[obstacle];
                let p = (o.x + t * d.x, o.y + t * d.y);
                if !ob.polygon.contains(p) {
                    return None;
                }
                let c = if ob.stripes {
                    [236, 236, 230]
                } else {
                    ob.color
                };
                Some((t, scale(c, 1.08)))
            }
            Shape::Person { c, r, h, color } => {
                let torso = 0.83 * h;
                let mut best = None;
                if let Some((t, n)) = cylinder(c, r, o, d, max_t) {
                    let z = o.z + t * d.z;
                    if (0.0..=torso).contains(&z) {
                        let f = 0.5 + 0.5 * (n.0 * LIGHT.0 + n.1 * LIGHT.1).max(0.0);
                        let base = if z < 0.47 * h { [48, 52, 66] } else { color };
                        best = Some((t, scale(base, f)));
                    }
                }
                let limit = best.map_or(max_t, |b: (f64, [f64; 3])| b.0);
                if let Some((t, n)) = cylinder(c, 0.42 * r, o, d, limit) {
                    let z = o.z + t * d.z;
                    if (torso..=h).contains(&z) {
                        let f = 0.55 + 0.45 * (n.0 * LIGHT.0 + n.1 * LIGHT.1).max(0.0);
                        let base = if z > 0.95 * h {
                            [58, 42, 30]
                        } else {
                            [222, 184, 150]
                        };
                        best = Some((t, scale(base, f)));
                    }
                }
                best
            }
        }
    }
}

/// The front of a detour sign at panel coordinates: `ax` ∈ [−1, 1] along the
/// arrow's direction, `sz` ∈ [−1, 1] bottom to top.
fn sign_face(ax: f64, sz: f64) -> [f64; 3] {
    const BLACK: [f64; 3] = [22.0, 20.0, 18.0];
    if ax.abs() > 0.92 || sz.abs() > 0.86 {
        return BLACK;
    }
    let shaft = (-0.65..=0.1).contains(&ax) && sz.abs() < 0.2;
    let head = (0.1..=0.7).contains(&ax) && sz.abs() < 0.62 * (0.7 - ax) / 0.6;
    if shaft || head {
        BLACK
    } else {
        [246.0, 134.0, 18.0]
    }
}
