//! The words the reader knows: the reserved words of SBT-raytracer 1.0 (spec §1.1, plus
//! `texture_uv`, `capped`), and the **extension table**: words that other courses' copies of the
//! project added. An extension word is reported as such wherever a keyword is expected, instead of
//! as an unknown keyword. To support an extension later, remove it from [`EXTENSIONS`] and teach
//! the parser the new word, as was done for `objfile` (a raystep extension: `trimesh` points and
//! faces from a Wavefront OBJ file).

/// Reserved words of the format (and the aliases `colour`, `polymesh`, and raystep's `objfile`).
pub const KEYWORDS: &[&str] = &[
    "ambient_light",
    "ambient",
    "aspectratio",
    "bottom_radius",
    "box",
    "camera",
    "capped",
    "color",
    "colour",
    "cone",
    "constant_attenuation_coeff",
    "cylinder",
    "diffuse",
    "direction",
    "directional_light",
    "emissive",
    "faces",
    "false",
    "fov",
    "gennormals",
    "height",
    "index",
    "linear_attenuation_coeff",
    "look_at",
    "map",
    "material",
    "materials",
    "name",
    "normals",
    "objfile",
    "point_light",
    "points",
    "polymesh",
    "position",
    "quadratic_attenuation_coeff",
    "quaternian",
    "reflective",
    "rotate",
    "SBT-raytracer",
    "scale",
    "shininess",
    "specular",
    "sphere",
    "square",
    "texture_uv",
    "top_radius",
    "transform",
    "translate",
    "transmissive",
    "trimesh",
    "true",
    "updir",
    "viewdir",
];

/// Words of other courses' extensions (UT-Austin, HKUST, student bells and whistles). Matched
/// case-sensitively as written in those files, and also in lower case.
pub const EXTENSIONS: &[&str] = &[
    "spot_light",
    "area_light",
    "warn_light",
    "light_radius",
    "csg",
    "torus",
    "quadric",
    "focaldistance",
    "aperture",
    "coneBoundray",
    "coneDirection",
    "coneAngle",
    "coneboundary",
    "conedirection",
    "background",
    "plane",
    "metaball",
    "particle",
    "texture_bump",
    "bump",
    "motion",
    "depth_of_field",
    "disk",
    "triangle",
];

/// Is `word` the name of another course's extension?
pub fn is_extension(word: &str) -> bool {
    EXTENSIONS
        .iter()
        .any(|e| *e == word || e.eq_ignore_ascii_case(word))
}

/// The message for an extension word.
pub fn extension_message(word: &str) -> String {
    format!(
        "unsupported extension '{word}' (from another course's copy of the project); \
         raystep supports SBT-raytracer 1.0 as the UW course defines it"
    )
}

/// Whether `word` is one of the keywords raystep reads.
pub fn is_keyword(word: &str) -> bool {
    KEYWORDS.contains(&word)
}

/// Levenshtein distance, giving up (returning `usize::MAX`) for long words.
fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    if a.len() > 40 || b.len() > 40 {
        return usize::MAX;
    }
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, ca) in a.iter().enumerate() {
        cur[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// The closest of `candidates` to `word` within edit distance 2 (first one on ties).
pub fn suggest<'a>(word: &str, candidates: &[&'a str]) -> Option<&'a str> {
    let mut best: Option<(usize, &'a str)> = None;
    for c in candidates {
        let d = edit_distance(word, c);
        if d <= 2 && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, c));
        }
    }
    best.map(|(_, c)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances() {
        assert_eq!(edit_distance("sphere", "sphere"), 0);
        assert_eq!(edit_distance("shpere", "sphere"), 2);
        assert_eq!(edit_distance("spher", "sphere"), 1);
        assert_eq!(edit_distance("", "box"), 3);
    }

    #[test]
    fn suggestions() {
        assert_eq!(suggest("spehre", &["box", "sphere"]), Some("sphere"));
        assert_eq!(suggest("cylindr", KEYWORDS), Some("cylinder"));
        assert_eq!(suggest("teapot", KEYWORDS), None);
        // `colr` is 1 away from `color` and 2 from `colour`: the closer wins.
        assert_eq!(suggest("colr", KEYWORDS), Some("color"));
    }

    #[test]
    fn extension_table() {
        assert!(is_extension("spot_light"));
        assert!(is_extension("coneBoundray"));
        assert!(is_extension("SPOT_LIGHT"));
        assert!(!is_extension("sphere"));
        // No word is both a keyword and an extension.
        assert!(EXTENSIONS.iter().all(|e| !is_keyword(e)));
        assert!(extension_message("csg").starts_with("unsupported extension 'csg' (from another"));
    }
}
