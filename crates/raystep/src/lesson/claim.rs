//! Claims: the facts a lesson's text relies on, each checked against the recorded tree or the
//! rendered picture.

use super::*;

/// A checkable fact about a pixel's tree.
#[derive(Debug, Clone, PartialEq)]
pub enum Claim {
    /// A node with this id exists.
    Node(String),
    /// No node with this id exists.
    NoNode(String),
    /// The node's ray hits an object of this kind (`sphere`, `box`, `square`, `trimesh`, ...).
    Hits(String, String),
    /// The node's ray misses everything.
    Misses(String),
    /// Some refraction in the tree (or at the given node) is total internal reflection.
    Tir(Option<String>),
    /// No refraction in the tree (or at the given node) is total internal reflection.
    NoTir(Option<String>),
    /// The node's ray enters the object it hits.
    Entering(String),
    /// The node's ray leaves the object it hits.
    Leaving(String),
    /// A shadow ray is fully blocked.
    Blocked(String),
    /// A shadow ray is partly transmitted (0 < attenuation < 1 somewhere).
    Filtered(String),
    /// A shadow ray reaches its light unattenuated.
    Lit(String),
    /// The node ended for this reason (`depth-limit`, `miss`, `nothing-to-trace`, `threshold`).
    Ends(String, EndReason),
    /// A ray finds the very object its origin lies on again, at `t < 1e-6`: self-intersection (a
    /// shadow ray crosses it, a reflected or refracted ray hits it).
    SelfHit(String),
    /// The ray does not find the object its origin lies on at `t < 1e-6`.
    NoSelfHit(String),
    /// The node's hit has a shading normal different from its geometric normal (interpolated).
    Interpolated(String),
    /// The node's light term for light `j` is distance-attenuated (`f < 1`).
    DistanceAttenuated(String, usize),
    /// A quantity of a node (see [`quantity`]) compares to a number: `value 0.T theta_i > 41.8`.
    Value(String, String, Cmp, f64),
    /// A quantity of the quadratic of a node's ray against a named sphere (`sphere#0`, as the
    /// dumps name objects), hit or not, compares to a number: `quadratic 0 sphere#0 disc < 0`.
    /// Quantities: `a`, `b`, `c`, `disc`, `root0`, `root1`.
    Quadratic(String, usize, String, Cmp, f64),
    /// The step's pixel differs between settings A and B by at least `by` levels (of 255) in
    /// some channel: `pixel-differs depth=1 depth=4 by 20`.
    PixelDiffers(Variant, Variant, u8),
    /// The step's pixel is the same 8-bit colour under settings A and B.
    PixelEquals(Variant, Variant),
    /// The brightest channel of the step's pixel under settings A compares to a level (of 255):
    /// `pixel-max step <= 40` (a dark pixel), `pixel-max shadows=off >= 100`.
    PixelMax(Variant, Cmp, u8),
    /// The share of the image's pixels whose 8-bit colour differs between settings A and B (by at
    /// least `by` levels in some channel, default 1) compares to a percentage:
    /// `image-differs shadows=off step >= 10 %`, `image-differs depth=3 depth=4 by 4 <= 3 %`.
    ImageDiffers(Variant, Variant, u8, Cmp, f64),
}

/// A comparison in a claim.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Cmp {
    /// `<`
    Lt,
    /// `<=`
    Le,
    /// `>`
    Gt,
    /// `>=`
    Ge,
}

impl Cmp {
    fn parse(s: &str) -> Option<Cmp> {
        Some(match s {
            "<" => Cmp::Lt,
            "<=" => Cmp::Le,
            ">" => Cmp::Gt,
            ">=" => Cmp::Ge,
            _ => return None,
        })
    }

    fn holds(self, a: f64, b: f64) -> bool {
        match self {
            Cmp::Lt => a < b,
            Cmp::Le => a <= b,
            Cmp::Gt => a > b,
            Cmp::Ge => a >= b,
        }
    }

    fn symbol(self) -> &'static str {
        match self {
            Cmp::Lt => "<",
            Cmp::Le => "<=",
            Cmp::Gt => ">",
            Cmp::Ge => ">=",
        }
    }
}

/// Settings a visual claim compares: as written (`depth=1,shadows=off`, or `step`) and parsed.
#[derive(Debug, Clone, PartialEq)]
pub struct Variant {
    /// As written in the claim.
    pub text: String,
    /// Parsed.
    pub settings: Settings,
}

impl Variant {
    fn parse(s: &str) -> Result<Variant, String> {
        Ok(Variant {
            text: s.to_string(),
            settings: Settings::parse_variant(s)?,
        })
    }

    /// How the variant reads in a sentence: `depth 1`, `shadows off`, `this step` (its own settings).
    pub fn describe(&self) -> String {
        if self.text == "step" {
            "this step".into()
        } else {
            self.text.replace('=', " ").replace(',', ", ")
        }
    }
}

impl Claim {
    /// Reads a claim as lessons write it (`tir 0.T`, `value 0 t < 1e-6`, ...).
    pub fn parse(s: &str) -> Result<Claim, String> {
        let w: Vec<&str> = s.split_whitespace().collect();
        let id = |i: usize| {
            w.get(i)
                .map(|x| x.to_string())
                .ok_or_else(|| format!("claim '{s}' needs a node id"))
        };
        Ok(match w.first().copied() {
            Some("node") => Claim::Node(id(1)?),
            Some("no-node") => Claim::NoNode(id(1)?),
            Some("hits") => Claim::Hits(
                id(1)?,
                w.get(2)
                    .ok_or_else(|| format!("claim '{s}' needs an object kind"))?
                    .to_string(),
            ),
            Some("misses") => Claim::Misses(id(1)?),
            Some("tir") => Claim::Tir(w.get(1).map(|x| x.to_string())),
            Some("no-tir") => Claim::NoTir(w.get(1).map(|x| x.to_string())),
            Some("entering") => Claim::Entering(id(1)?),
            Some("leaving") => Claim::Leaving(id(1)?),
            Some("blocked") => Claim::Blocked(id(1)?),
            Some("filtered") => Claim::Filtered(id(1)?),
            Some("lit") => Claim::Lit(id(1)?),
            Some("self-hit") => Claim::SelfHit(id(1)?),
            Some("no-self-hit") => Claim::NoSelfHit(id(1)?),
            Some("interpolated") => Claim::Interpolated(id(1)?),
            Some("attenuated") => {
                let light = w
                    .get(2)
                    .and_then(|x| x.trim_start_matches('L').parse::<usize>().ok())
                    .filter(|&j| j >= 1);
                Claim::DistanceAttenuated(
                    id(1)?,
                    light.ok_or_else(|| format!("claim '{s}': expected 'attenuated ID Lj'"))? - 1,
                )
            }
            Some("ends") => {
                let reason = match w.get(2).copied() {
                    Some("depth-limit") => EndReason::DepthLimit,
                    Some("miss") => EndReason::Miss,
                    Some("nothing-to-trace") => EndReason::NothingToTrace,
                    Some("traced") => EndReason::Traced,
                    Some("tir") => EndReason::Tir,
                    Some("threshold") => EndReason::Threshold,
                    Some("blocked") => EndReason::Blocked,
                    Some("reached-light") => EndReason::ReachedLight,
                    _ => return Err(format!("claim '{s}': unknown end reason")),
                };
                Claim::Ends(id(1)?, reason)
            }
            Some("value") => {
                let q = w.get(2).ok_or_else(|| {
                    format!("claim '{s}': expected 'value ID QUANTITY OP NUMBER'")
                })?;
                if !QUANTITIES.contains(&q.split('.').next().unwrap_or("")) {
                    return Err(format!("claim '{s}': unknown quantity '{q}'"));
                }
                let cmp = w
                    .get(3)
                    .and_then(|c| Cmp::parse(c))
                    .ok_or_else(|| format!("claim '{s}': expected <, <=, > or >="))?;
                let x = w
                    .get(4)
                    .and_then(|x| x.parse::<f64>().ok())
                    .ok_or_else(|| format!("claim '{s}': expected a number"))?;
                if w.len() != 5 {
                    return Err(format!(
                        "claim '{s}': expected 'value ID QUANTITY OP NUMBER'"
                    ));
                }
                Claim::Value(id(1)?, q.to_string(), cmp, x)
            }
            Some("quadratic") => {
                let usage =
                    || format!("claim '{s}': expected 'quadratic ID sphere#N QUANTITY OP NUMBER'");
                if w.len() != 6 {
                    return Err(usage());
                }
                let object = w[2]
                    .strip_prefix("sphere#")
                    .and_then(|n| n.parse::<usize>().ok())
                    .ok_or_else(usage)?;
                if !QUADRATIC.contains(&w[3]) {
                    return Err(format!(
                        "claim '{s}': unknown quantity '{}' (expected {})",
                        w[3],
                        QUADRATIC.join(", ")
                    ));
                }
                Claim::Quadratic(
                    id(1)?,
                    object,
                    w[3].to_string(),
                    Cmp::parse(w[4]).ok_or_else(usage)?,
                    w[5].parse::<f64>().map_err(|_| usage())?,
                )
            }
            Some("pixel-max") => {
                let usage = || format!("claim '{s}': expected 'pixel-max A OP LEVEL'");
                if w.len() != 4 {
                    return Err(usage());
                }
                Claim::PixelMax(
                    Variant::parse(w[1]).map_err(|e| format!("claim '{s}': {e}"))?,
                    Cmp::parse(w[2]).ok_or_else(usage)?,
                    w[3].parse().map_err(|_| usage())?,
                )
            }
            Some(kind @ ("pixel-differs" | "pixel-equals" | "image-differs")) => {
                let usage = || {
                    format!(
                        "claim '{s}': expected 'pixel-differs A B [by N]', 'pixel-equals A B' or \
                         'image-differs A B [by N] >= P %'"
                    )
                };
                let a = Variant::parse(w.get(1).ok_or_else(usage)?)
                    .map_err(|e| format!("claim '{s}': {e}"))?;
                let b = Variant::parse(w.get(2).ok_or_else(usage)?)
                    .map_err(|e| format!("claim '{s}': {e}"))?;
                match kind {
                    "pixel-differs" => match w.len() {
                        3 => Claim::PixelDiffers(a, b, 1),
                        5 if w[3] == "by" => Claim::PixelDiffers(
                            a,
                            b,
                            w[4].parse().ok().filter(|&n| n >= 1).ok_or_else(usage)?,
                        ),
                        _ => return Err(usage()),
                    },
                    "pixel-equals" if w.len() == 3 => Claim::PixelEquals(a, b),
                    "image-differs" => {
                        // `image-differs A B [by N] OP P %`
                        let (by, rest) = match w.get(3) {
                            Some(&"by") => (
                                w.get(4)
                                    .and_then(|n| n.parse::<u8>().ok())
                                    .filter(|&n| n >= 1)
                                    .ok_or_else(usage)?,
                                &w[5.min(w.len())..],
                            ),
                            _ => (1, &w[3..]),
                        };
                        if rest.len() != 3 || rest[2] != "%" {
                            return Err(usage());
                        }
                        Claim::ImageDiffers(
                            a,
                            b,
                            by,
                            Cmp::parse(rest[0]).ok_or_else(usage)?,
                            rest[1]
                                .parse()
                                .ok()
                                .filter(|p: &f64| (0.0..=100.0).contains(p))
                                .ok_or_else(usage)?,
                        )
                    }
                    _ => return Err(usage()),
                }
            }
            _ => return Err(format!("unknown claim '{s}'")),
        })
    }

    /// True for claims about the picture (checked on renders, not on the tree).
    pub fn is_visual(&self) -> bool {
        matches!(
            self,
            Claim::PixelDiffers(..)
                | Claim::PixelEquals(..)
                | Claim::PixelMax(..)
                | Claim::ImageDiffers(..)
        )
    }

    /// A claim the tree does not show as a sentence, for the lesson pane and the plain text: the
    /// claims about the picture and the sign of the discriminant of a sphere a ray may miss
    /// (`None` for the others: the tree shows them, and `--plain` prints a quadratic's numbers).
    pub fn describe(&self) -> Option<String> {
        Some(match self {
            Claim::Quadratic(id, o, q, c, x) if q == "disc" && *x == 0.0 && *c == Cmp::Lt => {
                format!("ray {id} misses sphere#{o}: b^2 - 4ac < 0, no real root")
            }
            Claim::Quadratic(id, o, q, c, x) if q == "disc" && *x == 0.0 => {
                format!("ray {id} against sphere#{o}: b^2 - 4ac {} 0", c.symbol())
            }
            Claim::PixelDiffers(a, b, 1) => format!(
                "this pixel changes from {} to {}",
                a.describe(),
                b.describe()
            ),
            Claim::PixelDiffers(a, b, n) => format!(
                "this pixel changes by at least {n}/255 from {} to {}",
                a.describe(),
                b.describe()
            ),
            Claim::PixelEquals(a, b) => format!(
                "this pixel is the same with {} as with {}",
                a.describe(),
                b.describe()
            ),
            Claim::PixelMax(a, c, n) => format!(
                "with {}, this pixel's brightest channel is {} {n}/255",
                a.describe(),
                c.symbol()
            ),
            Claim::ImageDiffers(a, b, by, c, p) => format!(
                "{} {} % of the picture changes{} from {} to {}",
                c.symbol(),
                crate::text::significant(*p, crate::text::SIGNIFICANT_DIGITS),
                if *by > 1 {
                    format!(" by at least {by}/255")
                } else {
                    String::new()
                },
                a.describe(),
                b.describe()
            ),
            _ => return None,
        })
    }

    /// Checks a visual claim on step `step` of lesson `l`, rendering through `cache`.
    pub(super) fn check_visual(
        &self,
        l: &Lesson,
        step: &Step,
        world: &World,
        cache: &mut RenderCache,
    ) -> Result<(), String> {
        let pixel = |v: &Variant| {
            let opts = l.variant_options(step, &v.settings);
            let s = RenderSettings::for_width(world, l.width, opts);
            let (x, y) = l.pixel(step);
            to_rgb8(trace_pixel(world, &s, x, y, NoRecord).0)
        };
        match self {
            Claim::PixelDiffers(a, b, by) => {
                let (pa, pb) = (pixel(a), pixel(b));
                let d = (0..3).map(|c| pa[c].abs_diff(pb[c])).max().unwrap_or(0);
                if d >= *by {
                    Ok(())
                } else {
                    Err(format!(
                        "{pa:?} with {} and {pb:?} with {} differ by {d}, not {by}",
                        a.text, b.text
                    ))
                }
            }
            Claim::PixelEquals(a, b) => {
                let (pa, pb) = (pixel(a), pixel(b));
                if pa == pb {
                    Ok(())
                } else {
                    Err(format!("{pa:?} with {} but {pb:?} with {}", a.text, b.text))
                }
            }
            Claim::PixelMax(a, cmp, n) => {
                let pa = pixel(a);
                let m = pa.into_iter().max().unwrap_or(0);
                if cmp.holds(f64::from(m), f64::from(*n)) {
                    Ok(())
                } else {
                    Err(format!("{pa:?} with {}", a.text))
                }
            }
            Claim::ImageDiffers(a, b, by, cmp, p) => {
                let oa = l.variant_options(step, &a.settings);
                let ob = l.variant_options(step, &b.settings);
                let ia = cache.image(world, l.width, oa);
                let ib = cache.image(world, l.width, ob);
                let differ = ia
                    .chunks_exact(3)
                    .zip(ib.chunks_exact(3))
                    .filter(|(x, y)| (0..3).any(|c| x[c].abs_diff(y[c]) >= *by))
                    .count();
                let share = 100.0 * differ as f64 / (ia.len() / 3).max(1) as f64;
                if cmp.holds(share, *p) {
                    Ok(())
                } else {
                    Err(format!(
                        "{} % of the pixels differ by {by} or more between {} and {}",
                        crate::text::significant(share, 4),
                        a.text,
                        b.text
                    ))
                }
            }
            _ => Err("not a visual claim".into()),
        }
    }

    /// Checks the claim against a recorded tree.
    pub fn check(&self, world: &World, tree: &PixelTree) -> Result<(), String> {
        let node = |id: &str| tree.node(id).ok_or_else(|| format!("no node {id}"));
        let ok = |c: bool, what: &str| if c { Ok(()) } else { Err(what.to_string()) };
        match self {
            Claim::Node(id) => node(id).map(|_| ()),
            Claim::NoNode(id) => ok(tree.node(id).is_none(), &format!("node {id} exists")),
            Claim::Hits(id, kind) => {
                let h = node(id)?.hit.ok_or(format!("{id} misses"))?;
                let k = world.scene.objects[h.hit.object as usize].shape.kind_name();
                ok(k == kind, &format!("{id} hits a {k}, not a {kind}"))
            }
            Claim::Misses(id) => ok(
                node(id)?.hit.is_none() && node(id)?.start.kind != RayKind::Shadow,
                &format!("{id} hits something"),
            ),
            Claim::Tir(None) => ok(tree.has_tir(), "no total internal reflection in the tree"),
            Claim::NoTir(None) => ok(!tree.has_tir(), "the tree has a total internal reflection"),
            Claim::Tir(Some(id)) | Claim::NoTir(Some(id)) => {
                let r = node(id)?.refract.ok_or(format!("{id} does not refract"))?;
                let want_tir = matches!(self, Claim::Tir(_));
                ok(
                    r.t.is_none() == want_tir,
                    &format!("{id}: TIR is {}", r.t.is_none()),
                )
            }
            Claim::Entering(id) => ok(
                !node(id)?.hit.ok_or(format!("{id} misses"))?.leaving,
                &format!("{id} leaves"),
            ),
            Claim::Leaving(id) => ok(
                node(id)?.hit.ok_or(format!("{id} misses"))?.leaving,
                &format!("{id} enters"),
            ),
            Claim::Blocked(id) => ok(
                shadow(tree, id)?.color == glam::DVec3::ZERO,
                &format!("{id} is not blocked"),
            ),
            Claim::Filtered(id) => {
                let c = shadow(tree, id)?.color;
                ok(
                    c.max_element() > 0.0 && c.min_element() < 1.0,
                    &format!("{id} attenuation is {c}"),
                )
            }
            Claim::Lit(id) => ok(
                shadow(tree, id)?.color == glam::DVec3::ONE,
                &format!("{id} is attenuated"),
            ),
            Claim::Ends(id, r) => ok(
                node(id)?.end == Some(*r),
                &format!("{id} ends with {:?}", node(id)?.end),
            ),
            Claim::SelfHit(id) | Claim::NoSelfHit(id) => {
                let n = node(id)?;
                let parent = n
                    .parent
                    .map(|p| &tree.nodes[p])
                    .ok_or(format!("{id} has no parent"))?;
                let own = parent
                    .hit
                    .ok_or(format!("{id}'s parent misses"))?
                    .hit
                    .object;
                // A shadow ray crosses its own surface; a reflected or refracted ray hits it.
                let self_hit = if n.start.kind == RayKind::Shadow {
                    n.crossings.iter().any(|c| c.object == own && c.t < 1e-6)
                } else {
                    n.hit.is_some_and(|h| h.hit.object == own && h.hit.t < 1e-6)
                };
                if matches!(self, Claim::SelfHit(_)) {
                    ok(self_hit, &format!("{id} does not hit its own surface"))
                } else {
                    ok(!self_hit, &format!("{id} hits its own surface"))
                }
            }
            Claim::Interpolated(id) => {
                let h = node(id)?.hit.ok_or(format!("{id} misses"))?;
                let is_mesh = matches!(
                    world.scene.objects[h.hit.object as usize].shape,
                    Shape::Mesh(_)
                );
                ok(
                    is_mesh && (h.hit.normal - h.hit.geometric_normal).length() > 1e-6,
                    &format!("{id} has no interpolated normal"),
                )
            }
            Claim::DistanceAttenuated(id, j) => {
                let t = node(id)?
                    .lights
                    .iter()
                    .find(|(t, _)| t.light == *j)
                    .ok_or(format!("{id} has no term for light {}", j + 1))?;
                ok(
                    t.0.distance_attenuation < 1.0,
                    &format!("{id} light {} is not attenuated", j + 1),
                )
            }
            Claim::Value(id, q, cmp, x) => {
                let v = quantity(world, tree, id, q)?;
                ok(
                    cmp.holds(v, *x),
                    &format!(
                        "{id} {q} is {}",
                        crate::text::significant(v, crate::text::SIGNIFICANT_DIGITS)
                    ),
                )
            }
            Claim::Quadratic(id, o, q, cmp, x) => {
                let n = node(id)?;
                let (qd, hit) = crate::quantities::quadratic_against(world, n, *o)
                    .ok_or(format!("object {o} is not a sphere"))?;
                // The lecture's sign test and the renderer's intersection must agree.
                if qd.discriminant < 0.0 && hit {
                    return Err(format!(
                        "disc is {} yet the sphere code finds a hit",
                        qd.discriminant
                    ));
                }
                let v = match q.as_str() {
                    "a" => qd.a,
                    "b" => qd.b,
                    "c" => qd.c,
                    "disc" => qd.discriminant,
                    "root0" => qd.roots.ok_or(format!("{id} has no real root"))?.0,
                    _ => qd.roots.ok_or(format!("{id} has no real root"))?.1,
                };
                ok(
                    cmp.holds(v, *x),
                    &format!(
                        "{id} against sphere#{o}: {q} is {}",
                        crate::text::significant(v, crate::text::SIGNIFICANT_DIGITS)
                    ),
                )
            }
            Claim::PixelDiffers(..)
            | Claim::PixelEquals(..)
            | Claim::PixelMax(..)
            | Claim::ImageDiffers(..) => {
                Err("a claim about the picture needs its lesson (check_claims)".into())
            }
        }
    }
}

/// Renders a lesson's claims compare, each once per set of options (claims of one lesson share
/// them: the image with shadows on is the reference of several steps).
#[derive(Default)]
pub struct RenderCache {
    images: Vec<(u32, TraceOptions, Vec<u8>)>,
}

impl RenderCache {
    pub(super) fn image(&mut self, world: &World, width: u32, opts: TraceOptions) -> Vec<u8> {
        if let Some((_, _, img)) = self
            .images
            .iter()
            .find(|(w, o, _)| *w == width && *o == opts)
        {
            return img.clone();
        }
        let s = RenderSettings::for_width(world, width, opts);
        let img = crate::render::render(world, &s, None).image.data;
        self.images.push((width, opts, img.clone()));
        img
    }
}

fn shadow<'t>(tree: &'t PixelTree, id: &str) -> Result<&'t crate::tree::Node, String> {
    let n = tree.node(id).ok_or_else(|| format!("no node {id}"))?;
    if n.start.kind == RayKind::Shadow {
        Ok(n)
    } else {
        Err(format!("{id} is not a shadow ray"))
    }
}
