//! Procedural ground textures, in world coordinates so they stay put as the
//! robot moves: floor tiles, sidewalk slabs, grass, gravel, asphalt and zebra
//! stripes, plus the colours of the sky and the distance haze.

use crate::scenario::Terrain;

/// A cheap integer hash (splitmix64 finaliser).
#[inline]
pub(crate) fn hash(ix: i64, iy: i64) -> u32 {
    let mut h = (ix as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (iy as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    h ^= h >> 30;
    h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h ^= h >> 27;
    h = h.wrapping_mul(0x94D0_49BB_1331_11EB);
    (h ^ (h >> 31)) as u32
}

/// Value noise in [-1, 1], constant over `cell`-sized squares.
#[inline]
fn noise(x: f64, y: f64, inv_cell: f64) -> f64 {
    let h = hash((x * inv_cell).floor() as i64, (y * inv_cell).floor() as i64);
    h as f64 * (2.0 / u32::MAX as f64) - 1.0
}

#[inline]
fn rgb(r: f64, g: f64, b: f64) -> [f64; 3] {
    [r, g, b]
}

#[inline]
fn add(c: [f64; 3], d: f64) -> [f64; 3] {
    [c[0] + d, c[1] + d, c[2] + d]
}

/// The asphalt colour at (x, y).
#[inline]
fn asphalt(x: f64, y: f64) -> [f64; 3] {
    add(rgb(70.0, 70.0, 74.0), 9.0 * noise(x, y, 33.0))
}

/// The colour of `terrain` at world point (x, y); `crossing` is a crosswalk's
/// crossing direction (radians).
pub(crate) fn terrain_color(terrain: Terrain, x: f64, y: f64, crossing: f64) -> [f64; 3] {
    match terrain {
        Terrain::IndoorFloor => {
            const TILE: f64 = 0.6;
            let (fx, fy) = ((x / TILE).rem_euclid(1.0), (y / TILE).rem_euclid(1.0));
            if fx < 0.025 || fy < 0.025 {
                return rgb(142.0, 137.0, 127.0);
            }
            let checker = ((x / TILE).floor() as i64 + (y / TILE).floor() as i64).rem_euclid(2);
            let base = if checker == 0 {
                rgb(206.0, 201.0, 189.0)
            } else {
                rgb(190.0, 184.0, 170.0)
            };
            add(
                base,
                5.0 * noise(x, y, 1.0 / TILE) + 3.0 * noise(x, y, 25.0),
            )
        }
        Terrain::Sidewalk => {
            const SLAB: f64 = 1.0;
            let (fx, fy) = ((x / SLAB).rem_euclid(1.0), (y / SLAB).rem_euclid(1.0));
            if fx < 0.02 || fy < 0.02 {
                return rgb(120.0, 119.0, 115.0);
            }
            add(
                rgb(184.0, 181.0, 174.0),
                10.0 * noise(x, y, 25.0) + 6.0 * noise(x, y, 1.0),
            )
        }
        Terrain::Grass => {
            let fine = noise(x, y, 33.0);
            let patch = noise(x + 0.31, y - 0.17, 2.0);
            rgb(
                70.0 + 10.0 * fine + 8.0 * patch,
                126.0 + 24.0 * fine + 14.0 * patch,
                50.0 + 6.0 * fine,
            )
        }
        Terrain::Gravel => {
            let h = hash((x * 40.0).floor() as i64, (y * 40.0).floor() as i64);
            let speck = h as f64 * (2.0 / u32::MAX as f64) - 1.0;
            let dark = if h.is_multiple_of(7) { 0.62 } else { 1.0 };
            let c = add(rgb(156.0, 146.0, 128.0), 34.0 * speck);
            [c[0] * dark, c[1] * dark, c[2] * dark]
        }
        Terrain::Road => asphalt(x, y),
        Terrain::Crosswalk => {
            const BAR: f64 = 0.5;
            let q = x * crossing.cos() + y * crossing.sin();
            if (q / BAR).floor() as i64 % 2 == 0 {
                add(rgb(232.0, 232.0, 226.0), 6.0 * noise(x, y, 25.0))
            } else {
                asphalt(x, y)
            }
        }
    }
}

/// The flatter colours of the top-down map: the same tiles, slabs and
/// stripes, without the fine noise (which would only make the PNG large).
pub(crate) fn map_color(terrain: Terrain, x: f64, y: f64, crossing: f64) -> [f64; 3] {
    match terrain {
        Terrain::Grass => rgb(84.0, 146.0, 62.0),
        Terrain::Gravel => rgb(170.0, 156.0, 132.0),
        Terrain::Road => rgb(72.0, 72.0, 76.0),
        Terrain::IndoorFloor => {
            const TILE: f64 = 0.6;
            let (fx, fy) = ((x / TILE).rem_euclid(1.0), (y / TILE).rem_euclid(1.0));
            if fx < 0.04 || fy < 0.04 {
                rgb(160.0, 155.0, 145.0)
            } else {
                rgb(210.0, 205.0, 193.0)
            }
        }
        Terrain::Sidewalk => {
            let (fx, fy) = (x.rem_euclid(1.0), y.rem_euclid(1.0));
            if fx < 0.03 || fy < 0.03 {
                rgb(140.0, 139.0, 135.0)
            } else {
                rgb(190.0, 188.0, 182.0)
            }
        }
        Terrain::Crosswalk => {
            let q = x * crossing.cos() + y * crossing.sin();
            if (q / 0.5).floor() as i64 % 2 == 0 {
                rgb(236.0, 236.0, 230.0)
            } else {
                rgb(72.0, 72.0, 76.0)
            }
        }
    }
}

/// Ground outside every region.
pub(crate) const VOID: [f64; 3] = [118.0, 122.0, 108.0];

/// The haze far things fade into.
const HAZE: [f64; 3] = [196.0, 206.0, 216.0];

/// Mixes `c` towards the haze for something `dist` metres away.
#[inline]
pub(crate) fn fog(c: [f64; 3], dist: f64) -> [f64; 3] {
    let f = dist / (dist + 110.0);
    [
        c[0] + (HAZE[0] - c[0]) * f,
        c[1] + (HAZE[1] - c[1]) * f,
        c[2] + (HAZE[2] - c[2]) * f,
    ]
}

/// The sky for a ray whose elevation has sine `s`.
#[inline]
pub(crate) fn sky(s: f64) -> [f64; 3] {
    let t = s.clamp(0.0, 1.0).sqrt();
    [
        206.0 + (105.0 - 206.0) * t,
        221.0 + (158.0 - 221.0) * t,
        236.0 + (222.0 - 236.0) * t,
    ]
}

/// The ceiling (indoor scenarios) at (x, y): light panels on a grid.
pub(crate) fn ceiling(x: f64, y: f64) -> [f64; 3] {
    const PANEL: f64 = 2.4;
    let (fx, fy) = ((x / PANEL).rem_euclid(1.0), (y / PANEL).rem_euclid(1.0));
    if (0.35..0.65).contains(&fx) && (0.3..0.7).contains(&fy) {
        rgb(246.0, 246.0, 238.0)
    } else {
        rgb(214.0, 212.0, 206.0)
    }
}

/// Clamps a float colour into bytes.
#[inline]
pub(crate) fn to_bytes(c: [f64; 3]) -> [u8; 3] {
    [
        c[0].clamp(0.0, 255.0) as u8,
        c[1].clamp(0.0, 255.0) as u8,
        c[2].clamp(0.0, 255.0) as u8,
    ]
}
