//! Terminal palettes and the perceptual quantizer of the stepper's preview.
//!
//! A terminal of 256 colours shows the xterm palette: a 6x6x6 cube (levels 0, 95, 135, 175, 215,
//! 255) and 24 greys (8, 18, ..., 238); its first 16 entries are themed by every terminal and are
//! left out. Rounding each channel to the nearest cube level picks colours far from the pixel as
//! the eye sees it (an orange turns pink): [`nearest`] searches the whole palette for the
//! perceptually nearest entry instead, by Euclidean distance in OKLab (Björn Ottosson's
//! perceptual space, in which that distance tracks perceived difference much better than RGB
//! does). Pattern dithering ([`Palette::plan`]) then mixes two nearby entries over each 2x2
//! block of pixels where that brings the block's colour closer by more than the texture costs.

use std::sync::OnceLock;
use std::sync::atomic::{AtomicU64, Ordering};

/// A colour in OKLab: lightness `l` in [0, 1], `a` green-red, `b` blue-yellow.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lab {
    /// Lightness, 0 (black) to 1 (white).
    pub l: f64,
    /// Green (negative) to red (positive).
    pub a: f64,
    /// Blue (negative) to yellow (positive).
    pub b: f64,
}

impl Lab {
    /// Squared Euclidean distance.
    pub fn dist2(self, o: Lab) -> f64 {
        (self.l - o.l).powi(2) + (self.a - o.a).powi(2) + (self.b - o.b).powi(2)
    }

    /// ΔE in OKLab, scaled by 100 so that 1 is about a just-noticeable difference (as CIE ΔE
    /// roughly is).
    pub fn delta_e(self, o: Lab) -> f64 {
        100.0 * self.dist2(o).sqrt()
    }

    /// Chroma: the distance from the grey of the same lightness.
    pub fn chroma(self) -> f64 {
        self.a.hypot(self.b)
    }

    /// How far this colour's hue turns from `o`'s, in degrees (0 to 180).
    pub fn hue_turn(self, o: Lab) -> f64 {
        let d = (self.b.atan2(self.a) - o.b.atan2(o.a)).to_degrees().abs() % 360.0;
        d.min(360.0 - d)
    }
}

/// sRGB byte to linear light.
fn linear_table() -> &'static [f64; 256] {
    static T: OnceLock<[f64; 256]> = OnceLock::new();
    T.get_or_init(|| {
        std::array::from_fn(|i| {
            let c = i as f64 / 255.0;
            if c <= 0.04045 {
                c / 12.92
            } else {
                ((c + 0.055) / 1.055).powf(2.4)
            }
        })
    })
}

/// Linear-light RGB (each in [0, 1]) to OKLab.
pub fn oklab_linear(r: f64, g: f64, b: f64) -> Lab {
    let l = 0.4122214708 * r + 0.5363325363 * g + 0.0514459929 * b;
    let m = 0.2119034982 * r + 0.6806995451 * g + 0.1073969566 * b;
    let s = 0.0883024619 * r + 0.2817188376 * g + 0.6299787005 * b;
    let (l, m, s) = (l.cbrt(), m.cbrt(), s.cbrt());
    Lab {
        l: 0.2104542553 * l + 0.7936177850 * m - 0.0040720468 * s,
        a: 1.9779984951 * l - 2.4285922050 * m + 0.4505937099 * s,
        b: 0.0259040371 * l + 0.7827717662 * m - 0.8086757660 * s,
    }
}

/// An sRGB byte triple to OKLab.
pub fn oklab(rgb: [u8; 3]) -> Lab {
    let t = linear_table();
    oklab_linear(t[rgb[0] as usize], t[rgb[1] as usize], t[rgb[2] as usize])
}

/// The mean of sRGB pixels, taken in linear light (as the eye averages neighbouring dots), in
/// OKLab.
pub fn mean_oklab(pixels: &[[u8; 3]]) -> Lab {
    let t = linear_table();
    let n = pixels.len().max(1) as f64;
    let mut sum = [0.0; 3];
    for p in pixels {
        for c in 0..3 {
            sum[c] += t[p[c] as usize];
        }
    }
    oklab_linear(sum[0] / n, sum[1] / n, sum[2] / n)
}

/// The levels of the xterm 6x6x6 colour cube.
pub const CUBE_LEVELS: [u8; 6] = [0, 95, 135, 175, 215, 255];

/// The RGB value of xterm-256 entry `i` (16..=255; 0..=15 as xterm's defaults).
pub fn xterm256(i: u8) -> [u8; 3] {
    match i {
        0..=15 => ANSI16[i as usize],
        16..=231 => {
            let k = i as usize - 16;
            [
                CUBE_LEVELS[k / 36],
                CUBE_LEVELS[(k / 6) % 6],
                CUBE_LEVELS[k % 6],
            ]
        }
        232..=255 => [8 + 10 * (i - 232); 3],
    }
}

/// xterm's default RGB values of the 16 ANSI colours, in index order (black, red, green,
/// yellow, blue, magenta, cyan, white, then the bright ones).
pub const ANSI16: [[u8; 3]; 16] = [
    [0, 0, 0],
    [205, 0, 0],
    [0, 205, 0],
    [205, 205, 0],
    [0, 0, 238],
    [205, 0, 205],
    [0, 205, 205],
    [229, 229, 229],
    [127, 127, 127],
    [255, 0, 0],
    [0, 255, 0],
    [255, 255, 0],
    [92, 92, 255],
    [255, 0, 255],
    [0, 255, 255],
    [255, 255, 255],
];

/// A palette to quantize to: its entries' terminal indices, and their colours in OKLab.
pub struct Palette {
    /// The terminal colour index of each entry.
    pub indices: Vec<u8>,
    labs: Vec<Lab>,
    /// The entries in linear light.
    linear: Vec<[f64; 3]>,
    /// Plans already made (see [`PlanCache`]).
    plans: PlanCache,
}

/// A direct-mapped cache of [`Palette::plan`]'s results, shared by every thread without a lock:
/// each slot holds a colour and its plan in one atomic word, so a reader sees a whole entry or a
/// miss. A preview's colours repeat from frame to frame (and a class's sessions share them), so
/// most lookups skip the search over the palette.
struct PlanCache {
    slots: Box<[AtomicU64]>,
}

/// 2^15 slots of 8 bytes: 256 KiB per palette.
const PLAN_CACHE_BITS: u32 = 15;

impl PlanCache {
    fn new() -> PlanCache {
        PlanCache {
            slots: (0..1usize << PLAN_CACHE_BITS)
                .map(|_| AtomicU64::new(0))
                .collect(),
        }
    }

    /// The colour and whether it is dithered, as 25 bits.
    fn key(rgb: [u8; 3], dither: bool) -> u32 {
        u32::from_le_bytes([rgb[0], rgb[1], rgb[2], 0]) | u32::from(dither) << 24
    }

    fn slot(&self, key: u32) -> &AtomicU64 {
        // Fibonacci hashing: neighbouring colours land far apart.
        let h = key.wrapping_mul(0x9E37_79B9) >> (32 - PLAN_CACHE_BITS);
        &self.slots[h as usize]
    }

    /// Bit 63 marks a filled slot; then the key (bits 32..57) and the plan (a, b, k).
    fn get(&self, key: u32) -> Option<Plan> {
        let w = self.slot(key).load(Ordering::Relaxed);
        (w >> 63 == 1 && (w >> 32) & 0x1FF_FFFF == u64::from(key)).then_some(Plan {
            a: w as u8,
            b: (w >> 8) as u8,
            k: (w >> 16) as u8,
        })
    }

    fn put(&self, key: u32, p: Plan) {
        let w = 1 << 63
            | u64::from(key) << 32
            | u64::from(p.k) << 16
            | u64::from(p.b) << 8
            | u64::from(p.a);
        self.slot(key).store(w, Ordering::Relaxed);
    }
}

impl Palette {
    fn of(indices: impl Iterator<Item = u8>) -> Palette {
        let indices: Vec<u8> = indices.collect();
        let labs = indices.iter().map(|&i| oklab(xterm256(i))).collect();
        let t = linear_table();
        let linear = indices
            .iter()
            .map(|&i| xterm256(i).map(|v| t[v as usize]))
            .collect();
        Palette {
            indices,
            labs,
            linear,
            plans: PlanCache::new(),
        }
    }

    /// The 240 entries 16..=255: the cube and the greys.
    pub fn xterm256() -> &'static Palette {
        static P: OnceLock<Palette> = OnceLock::new();
        P.get_or_init(|| Palette::of(16..=255))
    }

    /// The 16 ANSI colours.
    pub fn ansi16() -> &'static Palette {
        static P: OnceLock<Palette> = OnceLock::new();
        P.get_or_init(|| Palette::of(0..=15))
    }

    /// The 8 normal ANSI colours: the backgrounds the Linux console has.
    pub fn ansi8() -> &'static Palette {
        static P: OnceLock<Palette> = OnceLock::new();
        P.get_or_init(|| Palette::of(0..=7))
    }

    /// The terminal index of the entry perceptually nearest to `lab` (the first of equals).
    pub fn nearest_lab(&self, lab: Lab) -> u8 {
        let mut best = (f64::INFINITY, 0);
        for (k, e) in self.labs.iter().enumerate() {
            let d = lab.dist2(*e);
            if d < best.0 {
                best = (d, k);
            }
        }
        self.indices[best.1]
    }

    /// [`Palette::nearest_lab`] of an sRGB pixel.
    pub fn nearest(&self, rgb: [u8; 3]) -> u8 {
        self.nearest_lab(oklab(rgb))
    }
}

/// The nearest xterm-256 entry (16..=255) by OKLab distance.
pub fn nearest(rgb: [u8; 3]) -> u8 {
    Palette::xterm256().nearest(rgb)
}

/// Per-channel rounding to the cube (what most programs do, and what this module replaces): the
/// baseline the tests measure against.
pub fn cube_rounding(rgb: [u8; 3]) -> u8 {
    let level = |v: u8| {
        (0..6)
            .min_by_key(|&i| (v as i32 - CUBE_LEVELS[i] as i32).abs())
            .unwrap_or(0)
    };
    let [r, g, b] = rgb.map(level);
    (16 + 36 * r + 6 * g + b) as u8
}

/// The 4x4 Bayer matrix, thresholds 0..16.
const BAYER4: [[u8; 4]; 4] = [[0, 8, 2, 10], [12, 4, 14, 6], [3, 11, 1, 9], [15, 7, 13, 5]];

/// The ordered-dither offset of pixel `(x, y)`, in (-0.5, 0.5).
pub fn bayer(x: u32, y: u32) -> f64 {
    (BAYER4[(y % 4) as usize][(x % 4) as usize] as f64 + 0.5) / 16.0 - 0.5
}

/// ΔE (OKLab x 100) under which the nearest entry is shown without dithering: a pattern cannot
/// gain enough there to be worth any texture.
pub const NO_DITHER_BELOW: f64 = 2.0;

/// How many of the entries nearest a colour a pattern's two entries are chosen from.
const CANDIDATES: usize = 6;

/// The price of a pattern's texture in ΔE of colour error: a pattern is used only where it
/// brings the block's colour closer by more than this times its visibility ([`visibility`]).
pub const PATTERN_PRICE: f64 = 0.6;

/// How much a chroma difference between a pattern's two entries counts against a lightness
/// difference. The eye resolves lightness at far finer detail than hue or saturation (its
/// chromatic contrast sensitivity falls off several times sooner with spatial frequency), so a
/// checker of two equally light colours one pixel apart blends where a light/dark one reads as
/// texture.
pub const CHROMA_VISIBILITY: f64 = 0.05;

/// How visible a checker of entries `a` and `b` is, in ΔE units: their lightness difference,
/// plus a little of their chroma difference.
pub fn visibility(a: Lab, b: Lab) -> f64 {
    100.0 * ((a.l - b.l).abs() + CHROMA_VISIBILITY * (a.a - b.a).hypot(a.b - b.b))
}

/// How far (degrees of OKLab hue) a pattern's entry may turn from a coloured pixel's hue, or
/// further where the nearest entry alone turns further or is grey (a dark brown's nearest is a
/// grey; a grey and a dark red mixed keep more of its hue). Hue names are narrow where it
/// matters: a yellow between two cube levels is nearest a mix of an orange and a yellow-green,
/// each 25 degrees away, and the checker of the two reads as green specks on the floor, not as
/// yellow; the sky's two blues, 17 degrees away, read as blue.
pub const HUE_BAND: f64 = 20.0;

/// OKLab chroma (x 100) below which a colour has no hue worth keeping: a grey's mix may take
/// any two entries.
pub const HUELESS_BELOW: f64 = 4.0;

/// Whether `c` is too near grey to have a hue worth keeping ([`HUELESS_BELOW`]).
fn hueless(c: Lab) -> bool {
    100.0 * c.chroma() < HUELESS_BELOW
}

/// The 2x2 ordered-dither matrix: the order in which the four pixels of a block take the second
/// entry of a [`Plan`] (one, then the diagonal, then three).
const ORDER2: [[u8; 2]; 2] = [[0, 2], [3, 1]];

/// How a colour is shown in every 2x2 block: entry `b` on `k` of its four pixels, entry `a` on
/// the rest (`k` 0: `a` alone, flat).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Plan {
    /// The entry on the pixels the pattern leaves (all four when `k` is 0).
    pub a: u8,
    /// The entry on `k` of the four pixels.
    pub b: u8,
    /// How many of a block's four pixels show `b` (0 to 3).
    pub k: u8,
}

impl Plan {
    /// The entry at pixel `(x, y)`.
    pub fn at(self, x: u32, y: u32) -> u8 {
        if ORDER2[(y % 2) as usize][(x % 2) as usize] < self.k {
            self.b
        } else {
            self.a
        }
    }
}

impl Palette {
    /// The plan for `rgb`: the nearest entry alone, or a mix of two of the entries nearest to it
    /// (one, two or three of four pixels the second) whose mean, in linear light as the eye
    /// averages neighbouring dots, is closer to the colour by more than the pattern's price
    /// ([`PATTERN_PRICE`] times its [`visibility`]), both keeping to the colour's hue
    /// ([`HUE_BAND`]). Two entries, not four: a flat sky between two cube levels then shows the
    /// two nearest colours of about its lightness, not a light/dark checker of four.
    pub fn plan(&self, rgb: [u8; 3]) -> Plan {
        self.plan_for(rgb, true)
    }

    /// [`Palette::plan`] without the cache.
    fn search_plan(&self, rgb: [u8; 3]) -> Plan {
        let lab = oklab(rgb);
        // The nearest entries, nearest first.
        let mut near: Vec<(f64, usize)> = self
            .labs
            .iter()
            .enumerate()
            .map(|(k, e)| (lab.dist2(*e), k))
            .collect();
        let order = |p: &(f64, usize), q: &(f64, usize)| p.0.total_cmp(&q.0).then(p.1.cmp(&q.1));
        if near.len() > CANDIDATES {
            near.select_nth_unstable_by(CANDIDATES - 1, order);
            near.truncate(CANDIDATES);
        }
        near.sort_by(order);
        let first = near[0].1;
        let flat = Plan {
            a: self.indices[first],
            b: self.indices[first],
            k: 0,
        };
        let mut best = (100.0 * near[0].0.sqrt(), flat);
        if best.0 <= NO_DITHER_BELOW {
            return flat;
        }
        // The candidates that keep to the colour's hue. A nearest entry that is grey has lost
        // the hue already: any mix keeps more of it.
        let nearest = self.labs[first];
        let band = if hueless(nearest) {
            180.0
        } else {
            nearest.hue_turn(lab).max(HUE_BAND)
        };
        near.retain(|&(_, e)| {
            let e = self.labs[e];
            hueless(lab) || hueless(e) || e.hue_turn(lab) <= band
        });
        for (i, &(_, a)) in near.iter().enumerate() {
            for &(_, b) in &near[i + 1..] {
                let price = PATTERN_PRICE * visibility(self.labs[a], self.labs[b]);
                if price >= best.0 {
                    continue;
                }
                for k in 1..=3u8 {
                    let w = k as f64 / 4.0;
                    let mean: [f64; 3] = std::array::from_fn(|c| {
                        (1.0 - w) * self.linear[a][c] + w * self.linear[b][c]
                    });
                    let cost = lab.delta_e(oklab_linear(mean[0], mean[1], mean[2])) + price;
                    if cost < best.0 {
                        best = (
                            cost,
                            Plan {
                                a: self.indices[a],
                                b: self.indices[b],
                                k,
                            },
                        );
                    }
                }
            }
        }
        best.1
    }
}

impl Palette {
    /// [`Palette::plan`] with `dither`, else the nearest entry alone; either looked up in the
    /// palette's cache first.
    pub fn plan_for(&self, rgb: [u8; 3], dither: bool) -> Plan {
        let key = PlanCache::key(rgb, dither);
        if let Some(p) = self.plans.get(key) {
            return p;
        }
        let p = if dither {
            self.search_plan(rgb)
        } else {
            let n = self.nearest(rgb);
            Plan { a: n, b: n, k: 0 }
        };
        self.plans.put(key, p);
        p
    }
}

/// The palette index for pixel `(x, y)` of a preview: the nearest entry, or with `dither` the
/// entry [`Palette::plan`] puts there.
pub fn quantize(palette: &Palette, rgb: [u8; 3], x: u32, y: u32, dither: bool) -> u8 {
    palette.plan_for(rgb, dither).at(x, y)
}

/// The mono preview's glyphs with the ink each puts in a cell's quadrants (upper left, upper
/// right, lower left, lower right), in quarters: the block elements draw an edge to half a cell,
/// the shades draw flat tones. The first [`CONSOLE_GLYPHS`] are in the Linux console's font
/// (code page 437); the quadrant blocks after them are not.
pub const MONO_GLYPHS: [(char, [u8; 4]); 19] = [
    (' ', [0, 0, 0, 0]),
    ('█', [4, 4, 4, 4]),
    ('▀', [4, 4, 0, 0]),
    ('▄', [0, 0, 4, 4]),
    ('▌', [4, 0, 4, 0]),
    ('▐', [0, 4, 0, 4]),
    ('░', [1, 1, 1, 1]),
    ('▒', [2, 2, 2, 2]),
    ('▓', [3, 3, 3, 3]),
    ('▘', [4, 0, 0, 0]),
    ('▝', [0, 4, 0, 0]),
    ('▖', [0, 0, 4, 0]),
    ('▗', [0, 0, 0, 4]),
    ('▚', [4, 0, 0, 4]),
    ('▞', [0, 4, 4, 0]),
    ('▛', [4, 4, 4, 0]),
    ('▜', [4, 4, 0, 4]),
    ('▙', [4, 0, 4, 4]),
    ('▟', [0, 4, 4, 4]),
];

/// How many of [`MONO_GLYPHS`] the Linux console's font has.
pub const CONSOLE_GLYPHS: usize = 9;

/// The glyph whose ink is nearest (least squares) to a cell's four quadrant tones (0 black,
/// 1 full ink, in [`MONO_GLYPHS`]' order), among the console's glyphs only or all of them.
/// Ties go to the earlier, simpler glyph.
pub fn mono_glyph(quads: [f32; 4], console_only: bool) -> char {
    mono_glyph_weighted(quads, [1.0; 4], console_only)
}

/// [`mono_glyph`] with each quadrant's error weighted: a quadrant that must show (an outline)
/// outweighs what shares its cell.
pub fn mono_glyph_weighted(quads: [f32; 4], weights: [f32; 4], console_only: bool) -> char {
    let n = if console_only {
        CONSOLE_GLYPHS
    } else {
        MONO_GLYPHS.len()
    };
    let mut best = (f32::INFINITY, ' ');
    for &(c, ink) in &MONO_GLYPHS[..n] {
        let err: f32 = (0..4)
            .map(|i| weights[i] * (quads[i] - ink[i] as f32 / 4.0).powi(2))
            .sum();
        if err < best.0 {
            best = (err, c);
        }
    }
    best.1
}

/// The ink of a mono glyph in its four quadrants (0 to 1), or `None` for another character.
pub fn mono_ink(c: char) -> Option<[f32; 4]> {
    MONO_GLYPHS
        .iter()
        .find(|g| g.0 == c)
        .map(|g| g.1.map(|q| q as f32 / 4.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn oklab_of_white_black_and_a_primary() {
        // Reference values from Ottosson's definition: white (1, 0, 0), black 0, sRGB red
        // (0.627955, 0.224863, 0.125846).
        let w = oklab([255, 255, 255]);
        assert!(
            (w.l - 1.0).abs() < 1e-4 && w.a.abs() < 1e-4 && w.b.abs() < 1e-4,
            "{w:?}"
        );
        let k = oklab([0, 0, 0]);
        assert!(k.l.abs() < 1e-12);
        let r = oklab([255, 0, 0]);
        assert!((r.l - 0.627955).abs() < 1e-4, "{r:?}");
        assert!(
            (r.a - 0.224863).abs() < 1e-4 && (r.b - 0.125846).abs() < 1e-4,
            "{r:?}"
        );
    }

    #[test]
    fn mono_glyphs_by_their_quadrants() {
        // Ink per quadrant (upper left, upper right, lower left, lower right) as the Unicode
        // names say (QUADRANT UPPER LEFT AND LOWER LEFT AND LOWER RIGHT is ▙, ...).
        for (c, ink) in [
            ('▀', [1.0, 1.0, 0.0, 0.0]),
            ('▐', [0.0, 1.0, 0.0, 1.0]),
            ('▚', [1.0, 0.0, 0.0, 1.0]),
            ('▞', [0.0, 1.0, 1.0, 0.0]),
            ('▛', [1.0, 1.0, 1.0, 0.0]),
            ('▜', [1.0, 1.0, 0.0, 1.0]),
            ('▙', [1.0, 0.0, 1.0, 1.0]),
            ('▟', [0.0, 1.0, 1.0, 1.0]),
            ('▗', [0.0, 0.0, 0.0, 1.0]),
            ('▒', [0.5; 4]),
        ] {
            assert_eq!(mono_ink(c), Some(ink), "{c}");
            assert_eq!(mono_glyph(ink, false), c, "{c}");
        }
        // A soft edge: the upper half a little grey, the lower dark -> the upper half block.
        assert_eq!(mono_glyph([0.8, 0.9, 0.1, 0.0], false), '▀');
        // Flat tones: the nearest shade.
        assert_eq!(mono_glyph([0.3; 4], false), '░');
        assert_eq!(mono_glyph([0.7; 4], false), '▓');
        // A diagonal without quadrant glyphs (the console's font): errors ' ' 2, '█' 2, '▀' 2,
        // '▒' 4 x 0.25 = 1 -> the medium shade.
        assert_eq!(mono_glyph([1.0, 0.0, 0.0, 1.0], true), '▒');
        // An outline's black lower half under a middle grey: unweighted the light shade (error
        // 4 x 0.0625 against 2 x 0.25 for ' '), weighted 4 to 1 a glyph with no ink below (' '
        // and '▀' tie at 0.5).
        assert_eq!(mono_glyph([0.5, 0.5, 0.0, 0.0], false), '░');
        let g = mono_glyph_weighted([0.5, 0.5, 0.0, 0.0], [1.0, 1.0, 4.0, 4.0], false);
        assert_eq!(mono_ink(g).unwrap()[2..], [0.0, 0.0], "{g}");
        let console: String = MONO_GLYPHS[..CONSOLE_GLYPHS].iter().map(|g| g.0).collect();
        assert_eq!(console, " █▀▄▌▐░▒▓");
        assert_eq!(mono_ink('x'), None);
    }

    #[test]
    fn palette_colours_are_xterms() {
        assert_eq!(xterm256(16), [0, 0, 0]);
        assert_eq!(xterm256(231), [255, 255, 255]);
        assert_eq!(xterm256(16 + 36 * 5 + 6 * 2 + 1), [255, 135, 95]);
        assert_eq!(xterm256(232), [8, 8, 8]);
        assert_eq!(xterm256(255), [238, 238, 238]);
    }

    /// The nearest entry found by an independent search: every one of the 240 entries' RGB
    /// values converted here, compared by the same distance written out.
    fn brute_force(rgb: [u8; 3]) -> u8 {
        let p = oklab(rgb);
        let mut best = (f64::INFINITY, 0u8);
        for i in 16..=255u8 {
            let q = oklab(xterm256(i));
            let d = (p.l - q.l).powi(2) + (p.a - q.a).powi(2) + (p.b - q.b).powi(2);
            if d < best.0 {
                best = (d, i);
            }
        }
        best.1
    }

    #[test]
    fn the_quantizer_finds_what_a_brute_force_search_finds() {
        // Every colour on a lattice of step 5 (52^3 = 140608 colours), the palette's own
        // colours, and the greys.
        let mut n = 0;
        for r in (0..=255).step_by(5) {
            for g in (0..=255).step_by(5) {
                for b in (0..=255).step_by(5) {
                    let c = [r as u8, g as u8, b as u8];
                    assert_eq!(nearest(c), brute_force(c), "{c:?}");
                    n += 1;
                }
            }
        }
        assert_eq!(n, 52 * 52 * 52);
        for i in 16..=255u8 {
            // A palette colour is its own nearest (the cube's and ramp's values are distinct).
            assert_eq!(xterm256(nearest(xterm256(i))), xterm256(i), "entry {i}");
        }
        for v in 0..=255u8 {
            assert_eq!(nearest([v; 3]), brute_force([v; 3]));
        }
    }

    #[test]
    fn cached_plans_are_the_searched_ones_even_when_colours_share_a_slot() {
        // 2^15 slots for 2^24 colours: a lattice of 35,937 colours overfills the cache, so slots
        // are overwritten between the passes; every answer must still be its own colour's plan.
        let pal = Palette::of(16..=255);
        let lattice = || {
            (0..=255u8).step_by(8).flat_map(|r| {
                (0..=255u8)
                    .step_by(8)
                    .flat_map(move |g| (0..=255u8).step_by(8).map(move |b| [r, g, b]))
            })
        };
        for pass in 0..2 {
            for c in lattice() {
                assert_eq!(pal.plan(c), pal.search_plan(c), "{c:?}, pass {pass}");
            }
        }
        // Two colours in one slot answer each their own.
        let c = [10, 20, 30];
        let other = (0..=255u8)
            .flat_map(|g| (0..=255u8).map(move |b| [200, g, b]))
            .find(|&o| {
                std::ptr::eq(
                    pal.plans.slot(PlanCache::key(o, true)),
                    pal.plans.slot(PlanCache::key(c, true)),
                )
            })
            .unwrap();
        assert_ne!(pal.search_plan(c), pal.search_plan(other));
        for _ in 0..2 {
            assert_eq!(pal.plan(c), pal.search_plan(c));
            assert_eq!(pal.plan(other), pal.search_plan(other));
        }
    }

    #[test]
    fn a_pattern_keeps_to_the_hue_of_a_coloured_pixel() {
        // The whitted floor's yellow lies between cube levels; its nearest mix of all was an
        // orange (255,175,0) and a yellow-green (175,215,95), 25 degrees of hue either side,
        // which showed as green specks on the floor (it is now shown flat, 215,175,0).
        let pal = Palette::xterm256();
        let yellow = [216, 193, 33];
        let p = pal.plan(yellow);
        for e in [p.a, p.b] {
            assert!(![214, 149].contains(&e), "{p:?}");
        }
        // Over a lattice: each entry of a mix lies within the band of a coloured pixel's hue, or
        // within the nearest entry's turn if that is wider (hue angles computed here from
        // OKLab's a and b), or one of the two is nearly grey.
        let hue = |l: Lab| l.b.atan2(l.a).to_degrees();
        let turn = |q: Lab, c: Lab| {
            let t = (hue(q) - hue(c)).rem_euclid(360.0);
            t.min(360.0 - t)
        };
        let grey = |q: Lab| 100.0 * q.a.hypot(q.b) < HUELESS_BELOW;
        let mut mixes = 0;
        for r in (0..=255u8).step_by(17) {
            for g in (0..=255u8).step_by(17) {
                for b in (0..=255u8).step_by(17) {
                    let c = oklab([r, g, b]);
                    let p = pal.plan([r, g, b]);
                    if p.k == 0 || grey(c) {
                        continue;
                    }
                    mixes += 1;
                    let n = oklab(xterm256(nearest([r, g, b])));
                    if grey(n) {
                        continue;
                    }
                    let band = turn(n, c).max(HUE_BAND);
                    for e in [p.a, p.b] {
                        let q = oklab(xterm256(e));
                        assert!(
                            grey(q) || turn(q, c) <= band + 1e-9,
                            "{:?}: {p:?} turns {:.1} degrees",
                            [r, g, b],
                            turn(q, c)
                        );
                    }
                }
            }
        }
        assert!(mixes > 500, "{mixes}");
        // Where the nearest entry alone turns further than the band, the mix may turn as far:
        // a dark teal-green (0,102,68) lies between the cube's (0,95,0) and (0,95,95), and its
        // nearest entry turns 33 degrees.
        let p = pal.plan([0, 102, 68]);
        let mut mix = [p.a, p.b];
        mix.sort();
        assert!(p.k > 0 && mix == [22, 23], "{p:?}");
        // A dark brown's nearest entry is a grey, which has lost its hue already: a mix with
        // the cube's dark red (95,0,0) keeps some of it, however far that turns.
        let brown = [60, 35, 0];
        assert!(grey(oklab(xterm256(nearest(brown)))));
        let p = pal.plan(brown);
        assert!(p.k > 0 && [p.a, p.b].contains(&52), "{p:?}");
    }

    #[test]
    fn hue_turns_go_the_short_way_round() {
        let at = |deg: f64| {
            let r = deg.to_radians();
            Lab {
                l: 0.5,
                a: 0.1 * r.cos(),
                b: 0.1 * r.sin(),
            }
        };
        assert!((at(170.0).hue_turn(at(-170.0)) - 20.0).abs() < 1e-9);
        assert!((at(10.0).hue_turn(at(100.0)) - 90.0).abs() < 1e-9);
        assert!((at(-90.0).hue_turn(at(90.0)) - 180.0).abs() < 1e-9);
    }

    #[test]
    fn perceptual_nearest_keeps_an_orange_orange() {
        // The dragon's orange: channel rounding gives (255, 135, 95)... and an olive one gives a
        // grey-green; by OKLab the hue stays.
        let orange = [230, 120, 40];
        let p = nearest(orange);
        let c = xterm256(p);
        assert!(c[0] > c[1] && c[1] > c[2], "{c:?}");
        assert!(
            oklab(orange).delta_e(oklab(c))
                <= oklab(orange).delta_e(oklab(xterm256(cube_rounding(orange)))),
        );
    }

    #[test]
    fn bayer_offsets_average_to_zero_and_take_sixteen_levels() {
        let mut offsets = Vec::new();
        for y in 0..4 {
            for x in 0..4 {
                offsets.push(bayer(x, y));
            }
        }
        assert!(offsets.iter().sum::<f64>().abs() < 1e-12);
        // Sixteen distinct thresholds a sixteenth apart, in (-0.5, 0.5).
        offsets.sort_by(f64::total_cmp);
        for (k, o) in offsets.iter().enumerate() {
            assert!(
                (o - ((k as f64 + 0.5) / 16.0 - 0.5)).abs() < 1e-12,
                "{offsets:?}"
            );
        }
        // Dispersed: each aligned 2x2 block has one threshold in each quarter of the range.
        for (bx, by) in [(0, 0), (2, 0), (0, 2), (2, 2)] {
            let mut quarters: Vec<i32> = [(0, 0), (1, 0), (0, 1), (1, 1)]
                .iter()
                .map(|&(dx, dy)| ((bayer(bx + dx, by + dy) + 0.5) * 4.0).floor() as i32)
                .collect();
            quarters.sort();
            assert_eq!(quarters, [0, 1, 2, 3], "block at {bx},{by}");
        }
    }
}
