use super::*;
use crate::parse::lexer::tokenize;

fn trimesh(src: &str) -> TrimeshDesc {
    let d = Parser::new(src).parse_file().unwrap();
    match &d.items[..] {
        [TopItem::Node(Node::Primitive(p))] => match &p.shape {
            ShapeDesc::Trimesh(m) => (**m).clone(),
            s => panic!("not a trimesh: {s:?}"),
        },
        items => panic!("{items:?}"),
    }
}

#[test]
fn a_lexical_error_anywhere_wins_over_a_grammar_error() {
    // As if the whole file were tokenized first.
    let src = "SBT-raytracer 1.0\nfoo { }\n  sphere { } #";
    let e = Parser::new(src).parse_file().unwrap_err();
    assert_eq!(Err(e.clone()), tokenize(src).map(|_| ()));
    assert_eq!((e.span.line, e.span.col), (3, 14));
    assert_eq!(e.message, "unexpected character '#'");
    // Inside a list read by the fast path, and after it.
    let src = "SBT-raytracer 1.0\ntrimesh { points = ((0, 0, 0), (1, 1-1, 1)); }";
    let e = Parser::new(src).parse_file().unwrap_err();
    assert_eq!(
        (e.span.line, e.span.col, e.message.as_str()),
        (2, 36, "malformed number '1-1'")
    );
    assert_eq!(Err(e), tokenize(src).map(|_| ()));
    let src = "SBT-raytracer 1.0\ntrimesh { faces = ((0, 1, 2) (1, 2, 3)); } /* open";
    let e = Parser::new(src).parse_file().unwrap_err();
    assert_eq!((e.span.line, e.span.col), (2, 44));
    assert_eq!(e.message, "unterminated comment '/*'");
    assert_eq!(Err(e), tokenize(src).map(|_| ()));
}

#[test]
fn plain_and_general_reading_of_lists_agree() {
    // The same numbers, once plainly, once with what the fast path leaves to the general one
    // (comments, exponents, 16 digits, a form feed).
    let plain = "SBT-raytracer 1.0\ntrimesh { points = ((0.5, -1, 2.), (-.25, 3, 0.1000000000000001), (7, 8, 9));\n\
                 texture_uv = ((0, 1), (0.5, 0.5), (1, 0)); normals = ((0, 0, 1), (0, 0, 1), (0, 0, 1));\n\
                 faces = ((0, 1, 2), (2, 1, 0, 1), ()); }";
    let general = "SBT-raytracer 1.0\ntrimesh { points = ((5e-1, -1, 2.), (-.25 /* c */, 3, 0.1000000000000001000), (7, 8, 9e0));\n\
                   texture_uv = ((0, 1), (0.5, 5e-1), (1, 0)); normals = ((0, 0, 1), (0, 0, 1) // c\n, (0, 0, 1e0));\n\
                   faces = ((0, 1, 2), (2\x0c, 1, 0, 1), (/**/)); }";
    let (a, b) = (trimesh(plain), trimesh(general));
    let values = |m: &TrimeshDesc| {
        let faces: Vec<Vec<f64>> = m
            .faces
            .as_ref()
            .unwrap()
            .value
            .value
            .iter()
            .map(|f| f.value.to_vec())
            .collect();
        (
            m.points.as_ref().unwrap().value.value.clone(),
            m.normals.as_ref().unwrap().value.value.clone(),
            m.texture_uv.as_ref().unwrap().value.value.clone(),
            faces,
        )
    };
    assert_eq!(values(&a), values(&b));
    assert_eq!(
        values(&a).3,
        vec![vec![0.0, 1.0, 2.0], vec![2.0, 1.0, 0.0, 1.0], vec![]]
    );
    assert_eq!(values(&a).0[1].z.to_bits(), 0.1000000000000001f64.to_bits());
}
