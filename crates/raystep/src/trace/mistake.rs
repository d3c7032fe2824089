//! Teaching switches: the mistakes the lecture warns about, made on purpose.

/// A mistake the lecture warns about, made on purpose by a teaching switch so that a lesson can
/// show its artefact beside the right picture. Each is off by default and costs nothing when off.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Mistake {
    /// Normals carried to the world by `M` instead of `M^-T`: wrong wherever an object is scaled
    /// non-uniformly or sheared (rotations and uniform scales hide it).
    NormalsByM,
    /// No epsilon on spawned rays: `t > 0` and the origin exactly at the hit point, whatever the
    /// epsilon policy, so reflected, refracted and shadow rays find their own surface (acne).
    NoEpsilon,
    /// A ray leaving an object keeps the outward normal instead of negating it: shading,
    /// reflection and refraction inside use a normal that points away from the ray.
    NoNormalFlip,
    /// Shadow rays pass transmissive surfaces without multiplying in their kt: glass casts no
    /// shadow at all.
    NoGlassAttenuation,
}

impl Mistake {
    /// Every mistake, in the order the command line lists them.
    pub const ALL: [Mistake; 4] = [
        Mistake::NormalsByM,
        Mistake::NoEpsilon,
        Mistake::NoNormalFlip,
        Mistake::NoGlassAttenuation,
    ];

    /// The name `--mistake` takes.
    pub fn name(self) -> &'static str {
        match self {
            Mistake::NormalsByM => "normals-by-M",
            Mistake::NoEpsilon => "no-epsilon",
            Mistake::NoNormalFlip => "no-normal-flip",
            Mistake::NoGlassAttenuation => "no-glass-attenuation",
        }
    }

    /// Parses a name (case-insensitive: `normals-by-m` too).
    pub fn parse(s: &str) -> Result<Mistake, String> {
        Mistake::ALL
            .into_iter()
            .find(|m| m.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| {
                let names: Vec<&str> = Mistake::ALL.iter().map(|m| m.name()).collect();
                format!("'{s}' is not a mistake: {}", names.join(", "))
            })
    }

    fn bit(self) -> u8 {
        1 << (self as u8)
    }
}

/// The set of teaching switches that are on (none by default).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct Mistakes(u8);

impl Mistakes {
    /// None: the right algorithm.
    pub const NONE: Mistakes = Mistakes(0);

    #[must_use]
    /// These and `m`.
    pub fn with(self, m: Mistake) -> Mistakes {
        Mistakes(self.0 | m.bit())
    }

    #[must_use]
    /// These but `m`.
    pub fn without(self, m: Mistake) -> Mistakes {
        Mistakes(self.0 & !m.bit())
    }

    #[inline]
    /// Whether `m` is made.
    pub fn contains(self, m: Mistake) -> bool {
        self.0 & m.bit() != 0
    }

    /// No mistake: the right algorithm.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// The mistakes that are on, in [`Mistake::ALL`] order.
    pub fn iter(self) -> impl Iterator<Item = Mistake> {
        Mistake::ALL.into_iter().filter(move |m| self.contains(*m))
    }

    /// Their names joined by `+` (`normals-by-M+no-epsilon`), or `none`.
    pub fn names(self) -> String {
        if self.is_empty() {
            return "none".into();
        }
        self.iter().map(Mistake::name).collect::<Vec<_>>().join("+")
    }
}

impl FromIterator<Mistake> for Mistakes {
    fn from_iter<I: IntoIterator<Item = Mistake>>(it: I) -> Mistakes {
        it.into_iter().fold(Mistakes::NONE, Mistakes::with)
    }
}
