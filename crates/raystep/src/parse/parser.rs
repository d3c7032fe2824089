//! Phase 1: tokens to the description tree ([`super::desc`]), following the grammar of spec §1.3
//! with the union of the dialects the course's files use:
//!
//! * top-level `material = {..}` and `material {..}`; `material = name;` references anywhere;
//! * `name foo;` and `name = "foo";` in material blocks;
//! * every `;` after an attribute, a transform or a primitive is optional (also in trimeshes);
//!   stray `;` are skipped wherever an attribute or item may start;
//! * `material` inside a `{ group }` sets the default for the rest of the group;
//! * `colour` = `color`, `polymesh` = `trimesh`, cylinder `capped`, trimesh `texture_uv`;
//! * raystep's extension `objfile = "file.obj";` in a trimesh (see [`super::build`]).
//!
//! Errors point at the offending token. Nesting of transforms and groups is capped at
//! [`MAX_NESTING`].

use glam::{DVec2, DVec3, DVec4};

use super::desc::*;
use super::error::Located;
use super::keywords::{extension_message, is_extension, is_keyword, suggest};
use super::lexer::{Kind, Lexer, Token, clip};
use crate::scene::Span;

/// Maximum nesting of transforms and groups.
pub const MAX_NESTING: usize = 256;

type PResult<T> = Result<T, Located>;

const PRIMITIVES: &[&str] = &[
    "sphere", "box", "square", "cylinder", "cone", "trimesh", "polymesh",
];
const TRANSFORMS: &[&str] = &["translate", "rotate", "scale", "transform"];
const TOP_WORDS: &[&str] = &[
    "camera",
    "point_light",
    "directional_light",
    "ambient_light",
    "material",
    "sphere",
    "box",
    "square",
    "cylinder",
    "cone",
    "trimesh",
    "polymesh",
    "translate",
    "rotate",
    "scale",
    "transform",
];
const GROUP_WORDS: &[&str] = &[
    "material",
    "sphere",
    "box",
    "square",
    "cylinder",
    "cone",
    "trimesh",
    "polymesh",
    "translate",
    "rotate",
    "scale",
    "transform",
];
const MATERIAL_WORDS: &[&str] = &[
    "emissive",
    "ambient",
    "specular",
    "diffuse",
    "reflective",
    "transmissive",
    "shininess",
    "index",
    "name",
];
const CAMERA_WORDS: &[&str] = &[
    "position",
    "viewdir",
    "updir",
    "look_at",
    "fov",
    "aspectratio",
    "quaternian",
];
const POINT_LIGHT_WORDS: &[&str] = &[
    "position",
    "color",
    "colour",
    "constant_attenuation_coeff",
    "linear_attenuation_coeff",
    "quadratic_attenuation_coeff",
];
const DIRECTIONAL_LIGHT_WORDS: &[&str] = &["direction", "color", "colour"];
const AMBIENT_LIGHT_WORDS: &[&str] = &["color", "colour"];
const SIMPLE_WORDS: &[&str] = &["material", "name"];
const CYLINDER_WORDS: &[&str] = &["material", "name", "capped"];
const CONE_WORDS: &[&str] = &[
    "material",
    "name",
    "capped",
    "height",
    "bottom_radius",
    "top_radius",
];
const TRIMESH_WORDS: &[&str] = &[
    "material",
    "name",
    "points",
    "normals",
    "faces",
    "materials",
    "texture_uv",
    "gennormals",
    "objfile",
];

/// Phase 1: a recursive-descent parser over the tokens of one source.
pub struct Parser<'s> {
    src: &'s [u8],
    /// Where the token after `cur` starts.
    lexer: Lexer<'s>,
    /// The current token (one token of lookahead, read on demand: the file is never held as a
    /// list of tokens).
    cur: Token,
    /// The first lexical error, if the lexer met one; `cur` is then a stand-in end of file.
    lex_error: Option<Located>,
    depth: usize,
    /// Primitives read so far, and how many the file may have.
    objects: usize,
    max_objects: usize,
}

impl<'s> Parser<'s> {
    /// A parser at the start of `src` (text or the raw bytes of a file) that takes any number of
    /// objects (see [`Parser::with_max_objects`]).
    pub fn new<S: AsRef<[u8]> + ?Sized>(src: &'s S) -> Self {
        let src = src.as_ref();
        let mut p = Parser {
            src,
            lexer: Lexer::new(src),
            cur: Token {
                kind: Kind::Eof,
                span: Span::default(),
                start: 0,
                end: 0,
            },
            lex_error: None,
            depth: 0,
            objects: 0,
            max_objects: usize::MAX,
        };
        p.advance();
        p
    }

    /// Refuses a file of more than `max` primitives, at the first one too many: before its
    /// description is stored (every object takes memory, in the description and in the scene).
    pub fn with_max_objects(mut self, max: usize) -> Self {
        self.max_objects = max;
        self
    }

    // ----- token helpers -------------------------------------------------------------------

    /// Reads the next token into `cur`. A lexical error is kept and read as the end of the file.
    fn advance(&mut self) {
        if self.lex_error.is_some() {
            return;
        }
        match self.lexer.next_token() {
            Ok(t) => self.cur = t,
            Err(e) => {
                self.cur = Token {
                    kind: Kind::Eof,
                    span: e.span,
                    start: self.src.len(),
                    end: self.src.len(),
                };
                self.lex_error = Some(e);
            }
        }
    }

    fn peek(&self) -> Token {
        self.cur
    }

    fn next(&mut self) -> Token {
        let t = self.cur;
        if t.kind != Kind::Eof {
            self.advance();
        }
        t
    }

    fn text(&self, t: Token) -> &'s str {
        self.lexer.str_of(t.start, t.end)
    }

    fn describe(&self, t: Token) -> String {
        t.describe(self.src)
    }

    fn error<T>(&self, t: Token, message: String) -> PResult<T> {
        Err(Located {
            span: t.span,
            message,
        })
    }

    /// `expected WHAT CONTEXT, found TOKEN` at the current token.
    fn expected<T>(&self, what: &str, context: &str) -> PResult<T> {
        let t = self.peek();
        let context = if context.is_empty() {
            String::new()
        } else {
            format!(" {context}")
        };
        self.error(
            t,
            format!("expected {what}{context}, found {}", self.describe(t)),
        )
    }

    fn expect(&mut self, kind: Kind, what: &str, context: &str) -> PResult<Token> {
        if self.peek().kind == kind {
            Ok(self.next())
        } else {
            self.expected(what, context)
        }
    }

    fn eat(&mut self, kind: Kind) -> bool {
        if self.peek().kind == kind {
            self.next();
            true
        } else {
            false
        }
    }

    fn skip_semicolons(&mut self) {
        while self.eat(Kind::Semicolon) {}
    }

    fn is_word(&self, t: Token) -> bool {
        matches!(t.kind, Kind::Word { quoted: false })
    }

    /// The error for a word that is not allowed where a keyword of `allowed` was expected.
    fn unknown_word<T>(&self, t: Token, allowed: &[&str], place: &str) -> PResult<T> {
        let word = self.text(t);
        if !self.is_word(t) {
            return self.error(
                t,
                format!("expected a keyword {place}, found {}", self.describe(t)),
            );
        }
        if is_extension(word) {
            return self.error(t, extension_message(word));
        }
        if is_keyword(word) {
            let hint = match allowed {
                [] => String::new(),
                _ => format!(" (expected one of: {})", allowed.join(", ")),
            };
            return self.error(t, format!("'{word}' is not allowed {place}{hint}"));
        }
        let mut msg = format!("unknown keyword '{}' {place}", clip(word));
        if let Some(s) = suggest(word, allowed) {
            msg.push_str(&format!("; did you mean '{s}'?"));
        }
        self.error(t, msg)
    }

    // ----- values --------------------------------------------------------------------------

    fn scalar(&mut self, context: &str) -> PResult<Spanned<f64>> {
        let t = self.peek();
        match t.kind {
            Kind::Scalar(v) => {
                self.next();
                Ok(Spanned {
                    span: t.span,
                    value: v,
                })
            }
            _ => self.expected("a number", context),
        }
    }

    /// `( S , S , ... )` with exactly `N` numbers; `what` names the attribute in messages.
    fn tuple<const N: usize>(&mut self, what: &str) -> PResult<Spanned<[f64; N]>> {
        let open = self.expect(Kind::LParen, "'('", &format!("to start {what}"))?;
        let mut out = [0.0; N];
        for (i, slot) in out.iter_mut().enumerate() {
            if i > 0 {
                self.expect(Kind::Comma, "','", &format!("in {what} ({N} numbers)"))?;
            }
            *slot = self.scalar(&format!("in {what}"))?.value;
        }
        self.expect(
            Kind::RParen,
            "')'",
            &format!("to close {what} ({N} numbers)"),
        )?;
        Ok(Spanned {
            span: open.span,
            value: out,
        })
    }

    fn vec3(&mut self, what: &str) -> PResult<Spanned<DVec3>> {
        let s = self.tuple::<3>(what)?;
        Ok(Spanned {
            span: s.span,
            value: DVec3::from_array(s.value),
        })
    }

    fn vec4(&mut self, what: &str) -> PResult<Spanned<DVec4>> {
        let s = self.tuple::<4>(what)?;
        Ok(Spanned {
            span: s.span,
            value: DVec4::from_array(s.value),
        })
    }

    fn vec2(&mut self, what: &str) -> PResult<Spanned<DVec2>> {
        let s = self.tuple::<2>(what)?;
        Ok(Spanned {
            span: s.span,
            value: DVec2::from_array(s.value),
        })
    }

    fn boolean(&mut self, key: &str) -> PResult<Spanned<bool>> {
        let t = self.peek();
        let value = if t.is_kw(self.src, "true") {
            true
        } else if t.is_kw(self.src, "false") {
            false
        } else {
            return self.expected("'true' or 'false'", &format!("after '{key} ='"));
        };
        self.next();
        Ok(Spanned {
            span: t.span,
            value,
        })
    }

    /// Consumes `key =` (the key is the current token); returns the key's span.
    fn key_equals(&mut self) -> PResult<(Span, &'s str)> {
        let key = self.next();
        let word = self.text(key);
        self.expect(Kind::Equals, "'='", &format!("after '{word}'"))?;
        Ok((key.span, word))
    }

    fn attr_vec3(&mut self) -> PResult<Attr<DVec3>> {
        let (key, word) = self.key_equals()?;
        Ok(Attr {
            key,
            value: self.vec3(&format!("'{word}'"))?,
        })
    }

    fn attr_vec4(&mut self) -> PResult<Attr<DVec4>> {
        let (key, word) = self.key_equals()?;
        Ok(Attr {
            key,
            value: self.vec4(&format!("'{word}'"))?,
        })
    }

    fn attr_scalar(&mut self) -> PResult<Attr<f64>> {
        let (key, word) = self.key_equals()?;
        Ok(Attr {
            key,
            value: self.scalar(&format!("after '{word} ='"))?,
        })
    }

    fn attr_bool(&mut self) -> PResult<Attr<bool>> {
        let (key, word) = self.key_equals()?;
        Ok(Attr {
            key,
            value: self.boolean(word)?,
        })
    }

    /// A name: a quoted string or a bare word.
    fn name_value(&mut self, context: &str) -> PResult<Spanned<String>> {
        let t = self.peek();
        match t.kind {
            Kind::Word { .. } => {
                self.next();
                Ok(Spanned {
                    span: t.span,
                    value: t.string(self.src),
                })
            }
            _ => self.expected("a name", context),
        }
    }

    /// A file name: a quoted string or a bare word, kept as the bytes the file has.
    fn file_value(&mut self, context: &str) -> PResult<Spanned<FileName>> {
        let t = self.peek();
        match t.kind {
            Kind::Word { .. } => {
                self.next();
                Ok(Spanned {
                    span: t.span,
                    value: FileName(t.bytes(self.src).to_vec()),
                })
            }
            _ => self.expected("a name", context),
        }
    }

    /// `( item , item , ... )`, possibly empty: calls `item` for each item (it keeps what it
    /// reads) and returns the position of the `(`.
    fn list(
        &mut self,
        what: &str,
        mut item: impl FnMut(&mut Self) -> PResult<()>,
    ) -> PResult<Span> {
        let open = self.expect(Kind::LParen, "'('", &format!("to start the {what} list"))?;
        if self.eat(Kind::RParen) {
            return Ok(open.span);
        }
        loop {
            item(self)?;
            if self.eat(Kind::RParen) {
                break;
            }
            if !self.eat(Kind::Comma) {
                return self.expected("',' or ')'", &format!("in the {what} list"));
            }
        }
        Ok(open.span)
    }

    // ----- the fast path for big lists -------------------------------------------------------
    //
    // A 1M-triangle trimesh is millions of `(x, y, z)` and `(i, j, k)` items. Reading them token
    // by token costs a token, a `Vec` per face and a formatted error context per number; instead
    // an item written plainly (ASCII whitespace, numbers without exponent and of at most 15
    // digits, no comments) is read straight from the text into its value. Anything else, errors
    // included, makes the fast path give up before it consumed anything, and the general path
    // reads the item: same values (see `lexer::plain_number`), same errors.

    /// `( n , n , ... )` with exactly `N` plain numbers, when the current token is its `(`.
    fn plain_tuple<const N: usize>(&mut self) -> Option<[f64; N]> {
        if self.cur.kind != Kind::LParen || self.lex_error.is_some() {
            return None;
        }
        let mut lx = self.lexer;
        let mut out = [0.0; N];
        for (i, slot) in out.iter_mut().enumerate() {
            if i > 0 && !lx.eat_plain(b',') {
                return None;
            }
            *slot = lx.plain_scalar()?;
        }
        if !lx.eat_plain(b')') {
            return None;
        }
        self.lexer = lx;
        self.advance();
        Some(out)
    }

    /// A face `( n , n , ... )` of plain numbers, when the current token is its `(`; true if it
    /// was read and added to `faces`.
    fn plain_face(&mut self, faces: &mut FaceList) -> bool {
        if self.cur.kind != Kind::LParen || self.lex_error.is_some() {
            return false;
        }
        let mut lx = self.lexer;
        if !lx.eat_plain(b')') {
            loop {
                let Some(v) = lx.plain_scalar() else {
                    faces.drop_open_face();
                    return false;
                };
                faces.push_index(v);
                if lx.eat_plain(b')') {
                    break;
                }
                if !lx.eat_plain(b',') {
                    faces.drop_open_face();
                    return false;
                }
            }
        }
        faces.close_face(self.cur.span);
        self.lexer = lx;
        self.advance();
        true
    }

    /// One `( x , y , z )` of a `points` or `normals` list.
    fn list_vec3(&mut self, key: &str) -> PResult<DVec3> {
        match self.plain_tuple::<3>() {
            Some(v) => Ok(DVec3::from_array(v)),
            None => Ok(self.vec3(&format!("a vertex of '{key}'"))?.value),
        }
    }

    /// One `( u , v )` of a `texture_uv` list.
    fn list_vec2(&mut self) -> PResult<DVec2> {
        match self.plain_tuple::<2>() {
            Some(v) => Ok(DVec2::from_array(v)),
            None => Ok(self.vec2("an entry of 'texture_uv'")?.value),
        }
    }

    /// One face of a `faces` list, added to `faces`.
    fn list_face(&mut self, faces: &mut FaceList) -> PResult<()> {
        if self.plain_face(faces) {
            return Ok(());
        }
        let span = self.list("face index", |q| {
            faces.push_index(q.scalar("as a face index")?.value);
            Ok(())
        })?;
        faces.close_face(span);
        Ok(())
    }

    fn close_block(&mut self, open: Token, what: &str) -> PResult<()> {
        if self.peek().kind == Kind::Eof {
            let s = open.span;
            return self.expected(
                "'}'",
                &format!("to close the {what} opened at {}:{}", s.line, s.col),
            );
        }
        Ok(())
    }

    // ----- file and top level --------------------------------------------------------------

    /// The whole file. Errors are those of tokenizing the whole file first: the first lexical
    /// error anywhere in the file wins over a grammar error before it.
    pub fn parse_file(&mut self) -> PResult<SceneDesc> {
        let result = self.file();
        if result.is_err() {
            // Read the rest of the file for a lexical error.
            while self.lex_error.is_none() && self.cur.kind != Kind::Eof {
                self.advance();
            }
        }
        match self.lex_error.take() {
            Some(e) => Err(e),
            None => result,
        }
    }

    fn file(&mut self) -> PResult<SceneDesc> {
        let head = self.peek();
        if !head.is_kw(self.src, "SBT-raytracer") {
            return self.expected("the header 'SBT-raytracer 1.0'", "at the start of the file");
        }
        self.next();
        let version = self.scalar("after 'SBT-raytracer'")?;
        if version.value > 1.1 {
            let v = version.value;
            // `1e308`, not its 309 digits.
            let shown = if v < 1e16 {
                v.to_string()
            } else {
                format!("{v:e}")
            };
            return Err(Located {
                span: version.span,
                message: format!(
                    "version number {shown} is too high; only able to parse v1.1 and below"
                ),
            });
        }
        let mut items = Vec::new();
        loop {
            let t = self.peek();
            match t.kind {
                Kind::Eof => break,
                Kind::Semicolon => {
                    self.next();
                }
                Kind::LBrace => items.push(TopItem::Node(self.transformable("")?)),
                Kind::Word { quoted: false } => {
                    let item = match self.text(t) {
                        "camera" => TopItem::Camera(Box::new(self.camera()?)),
                        "point_light" => TopItem::PointLight(Box::new(self.point_light()?)),
                        "directional_light" => {
                            TopItem::DirectionalLight(Box::new(self.directional_light()?))
                        }
                        "ambient_light" => TopItem::AmbientLight(Box::new(self.ambient_light()?)),
                        "material" => {
                            self.next();
                            self.eat(Kind::Equals);
                            let m = self.material_value("after 'material'")?;
                            TopItem::DefaultMaterial(Box::new(m))
                        }
                        w if PRIMITIVES.contains(&w) || TRANSFORMS.contains(&w) => {
                            TopItem::Node(self.transformable("")?)
                        }
                        _ => return self.unknown_word(t, TOP_WORDS, "at top level"),
                    };
                    items.push(item);
                }
                Kind::Word { quoted: true } => {
                    return self.unknown_word(t, TOP_WORDS, "at top level");
                }
                _ => {
                    return self.expected(
                        "a camera, light, material, geometry or transform",
                        "at top level",
                    );
                }
            }
        }
        Ok(SceneDesc { version, items })
    }

    // ----- transformables ------------------------------------------------------------------

    /// A primitive, a transform or a group. `parent` names the enclosing transform for messages.
    fn transformable(&mut self, parent: &str) -> PResult<Node> {
        let t = self.peek();
        if self.depth >= MAX_NESTING {
            return self.error(
                t,
                format!("nesting too deep: more than {MAX_NESTING} nested transforms and groups"),
            );
        }
        self.depth += 1;
        let r = self.transformable_inner(t, parent);
        self.depth -= 1;
        r
    }

    fn transformable_inner(&mut self, t: Token, parent: &str) -> PResult<Node> {
        let context = if parent.is_empty() {
            String::new()
        } else {
            format!("as the child of '{parent}'")
        };
        match t.kind {
            Kind::LBrace => return self.group().map(Node::Group),
            Kind::Word { quoted: false } => {}
            Kind::Word { quoted: true } => return self.unknown_word(t, GROUP_WORDS, &context),
            _ => return self.expected("geometry, a transform or '{'", &context),
        }
        let word = self.text(t);
        if TRANSFORMS.contains(&word) {
            return self.transform(word).map(|d| Node::Transform(Box::new(d)));
        }
        if PRIMITIVES.contains(&word) {
            if self.objects >= self.max_objects {
                return self.error(
                    t,
                    format!(
                        "too many objects: a scene may have at most {} primitives",
                        self.max_objects
                    ),
                );
            }
            self.objects += 1;
            return self.primitive(word).map(|p| Node::Primitive(Box::new(p)));
        }
        let place = if context.is_empty() {
            "here".to_string()
        } else {
            context
        };
        self.unknown_word(t, &GROUP_WORDS[1..], &place)
    }

    fn group(&mut self) -> PResult<GroupDesc> {
        let open = self.next();
        let mut items = Vec::new();
        loop {
            self.close_block(open, "group")?;
            let t = self.peek();
            match t.kind {
                Kind::RBrace => {
                    self.next();
                    break;
                }
                Kind::Semicolon => {
                    self.next();
                }
                Kind::Word { quoted: false } if self.text(t) == "material" => {
                    self.next();
                    self.eat(Kind::Equals);
                    items.push(GroupItem::DefaultMaterial(
                        self.material_value("after 'material'")?,
                    ));
                }
                Kind::Word { quoted: false } | Kind::LBrace => {
                    let w = self.text(t);
                    if t.kind == Kind::LBrace || PRIMITIVES.contains(&w) || TRANSFORMS.contains(&w)
                    {
                        items.push(GroupItem::Node(self.transformable("")?));
                    } else {
                        return self.unknown_word(t, GROUP_WORDS, "inside a group");
                    }
                }
                Kind::Word { quoted: true } => {
                    return self.unknown_word(t, GROUP_WORDS, "inside a group");
                }
                _ => {
                    return self.expected("geometry, a transform, 'material' or '}'", "in a group");
                }
            }
        }
        Ok(GroupDesc {
            span: open.span,
            items,
        })
    }

    fn transform(&mut self, word: &'s str) -> PResult<TransformDesc> {
        let kw = self.next();
        self.expect(Kind::LParen, "'('", &format!("after '{word}'"))?;
        let num = |p: &mut Self| -> PResult<f64> {
            let v = p.scalar(&format!("in '{word}'"))?.value;
            p.expect(Kind::Comma, "','", &format!("after a number in '{word}'"))?;
            Ok(v)
        };
        let kind = match word {
            "translate" => {
                let (x, y, z) = (num(self)?, num(self)?, num(self)?);
                TransformKind::Translate(DVec3::new(x, y, z))
            }
            "rotate" => {
                let (x, y, z, a) = (num(self)?, num(self)?, num(self)?, num(self)?);
                TransformKind::Rotate {
                    axis: DVec3::new(x, y, z),
                    angle: a,
                }
            }
            "scale" => {
                let s = num(self)?;
                if matches!(self.peek().kind, Kind::Scalar(_)) {
                    let (y, z) = (num(self)?, num(self)?);
                    TransformKind::Scale(DVec3::new(s, y, z))
                } else {
                    TransformKind::ScaleUniform(s)
                }
            }
            _ => {
                let mut rows = [DVec4::ZERO; 4];
                for (i, row) in rows.iter_mut().enumerate() {
                    *row = self.vec4(&format!("row {} of 'transform'", i + 1))?.value;
                    self.expect(
                        Kind::Comma,
                        "','",
                        &format!("after row {} of 'transform'", i + 1),
                    )?;
                }
                TransformKind::Matrix(Box::new(rows))
            }
        };
        let child = self.transformable(word)?;
        self.skip_semicolons();
        self.expect(
            Kind::RParen,
            "')'",
            &format!("to close '{word}' (it wraps exactly one item)"),
        )?;
        Ok(TransformDesc {
            span: kw.span,
            kind,
            child,
        })
    }

    fn primitive(&mut self, word: &'s str) -> PResult<PrimitiveDesc> {
        let kw = self.next();
        let open = self.expect(Kind::LBrace, "'{'", &format!("after '{word}'"))?;
        let (mut shape, allowed) = match word {
            "sphere" => (ShapeDesc::Sphere, SIMPLE_WORDS),
            "box" => (ShapeDesc::Box, SIMPLE_WORDS),
            "square" => (ShapeDesc::Square, SIMPLE_WORDS),
            "cylinder" => (ShapeDesc::Cylinder { capped: None }, CYLINDER_WORDS),
            "cone" => (ShapeDesc::Cone(Box::default()), CONE_WORDS),
            _ => (ShapeDesc::Trimesh(Box::default()), TRIMESH_WORDS),
        };
        let mut prim = PrimitiveDesc {
            span: kw.span,
            shape: ShapeDesc::Sphere,
            name: None,
            materials: vec![],
        };
        let place = format!("in a {word}");
        loop {
            self.close_block(open, word)?;
            let t = self.peek();
            match t.kind {
                Kind::RBrace => {
                    self.next();
                    break;
                }
                Kind::Semicolon => {
                    self.next();
                    continue;
                }
                Kind::Word { quoted: false } => {}
                _ => return self.unknown_word(t, allowed, &place),
            }
            let key = self.text(t);
            if !allowed.contains(&key) {
                return self.unknown_word(t, allowed, &place);
            }
            match key {
                "material" => {
                    self.next();
                    self.eat(Kind::Equals);
                    let value = self.material_value("after 'material ='")?;
                    let span = match &value {
                        MaterialRef::Block(b) => b.span,
                        MaterialRef::Named(n) => n.span,
                    };
                    prim.materials.push(Attr {
                        key: t.span,
                        value: Spanned { span, value },
                    });
                }
                "name" => {
                    self.next();
                    self.eat(Kind::Equals);
                    let value = self.name_value("after 'name ='")?;
                    prim.name = Some(Attr { key: t.span, value });
                }
                _ => self.shape_attr(&mut shape, key, prim.materials.len())?,
            }
        }
        prim.shape = shape;
        Ok(prim)
    }

    /// A shape-specific attribute; `n_materials` is how many `material =` were read so far.
    fn shape_attr(&mut self, shape: &mut ShapeDesc, key: &str, n_materials: usize) -> PResult<()> {
        match shape {
            ShapeDesc::Cylinder { capped } => *capped = Some(self.attr_bool()?),
            ShapeDesc::Cone(c) => match key {
                "capped" => c.capped = Some(self.attr_bool()?),
                "height" => c.height = Some(self.attr_scalar()?),
                "bottom_radius" => c.bottom_radius = Some(self.attr_scalar()?),
                _ => c.top_radius = Some(self.attr_scalar()?),
            },
            ShapeDesc::Trimesh(m) => match key {
                "gennormals" => m.gennormals = Some(self.next().span),
                "objfile" => {
                    let (k, _) = self.key_equals()?;
                    let value = self.file_value("after 'objfile =' (a file name in quotes)")?;
                    m.objfile = Some(Attr { key: k, value });
                }
                "points" | "normals" => {
                    let (k, _) = self.key_equals()?;
                    let mut points = Vec::new();
                    let span = self.list(key, |p| {
                        points.push(p.list_vec3(key)?);
                        Ok(())
                    })?;
                    let attr = Some(Attr {
                        key: k,
                        value: Spanned {
                            span,
                            value: points,
                        },
                    });
                    if key == "points" {
                        m.points = attr;
                    } else {
                        m.normals = attr;
                    }
                }
                "texture_uv" => {
                    let (k, _) = self.key_equals()?;
                    let mut uvs = Vec::new();
                    let span = self.list(key, |p| {
                        uvs.push(p.list_vec2()?);
                        Ok(())
                    })?;
                    m.texture_uv = Some(Attr {
                        key: k,
                        value: Spanned { span, value: uvs },
                    });
                }
                "faces" => {
                    let (k, _) = self.key_equals()?;
                    let mut faces = FaceList::default();
                    let span = self.list("faces", |p| p.list_face(&mut faces))?;
                    m.faces = Some(Attr {
                        key: k,
                        value: Spanned { span, value: faces },
                    });
                }
                _ => {
                    let (k, _) = self.key_equals()?;
                    let mut list = Vec::new();
                    let span = self.list("materials", |p| {
                        list.push(p.material_value("in 'materials'")?);
                        Ok(())
                    })?;
                    let parent = n_materials.checked_sub(1);
                    m.materials = Some(VertexMaterials {
                        key: k,
                        list: Spanned { span, value: list },
                        parent,
                    });
                }
            },
            // Simple shapes only allow `material` and `name`, handled by the caller.
            _ => {}
        }
        Ok(())
    }

    // ----- materials -----------------------------------------------------------------------

    /// `{ ... }` or a material name.
    fn material_value(&mut self, context: &str) -> PResult<MaterialRef> {
        let t = self.peek();
        match t.kind {
            Kind::LBrace => Ok(MaterialRef::Block(self.material_block()?)),
            Kind::Word { .. } => {
                self.next();
                Ok(MaterialRef::Named(Spanned {
                    span: t.span,
                    value: t.string(self.src),
                }))
            }
            _ => self.expected("'{' or a material name", context),
        }
    }

    fn material_block(&mut self) -> PResult<MaterialDesc> {
        let open = self.next();
        let mut desc = MaterialDesc {
            span: open.span,
            name: None,
            params: Vec::new(),
        };
        loop {
            self.close_block(open, "material")?;
            let t = self.peek();
            match t.kind {
                Kind::RBrace => {
                    self.next();
                    break;
                }
                Kind::Semicolon => {
                    self.next();
                    continue;
                }
                Kind::Word { quoted: false } => {}
                _ => return self.unknown_word(t, MATERIAL_WORDS, "in a material"),
            }
            let word = self.text(t);
            if word == "name" {
                self.next();
                self.eat(Kind::Equals);
                desc.name = Some(self.name_value("after 'name'")?);
                continue;
            }
            let Some(key) = MaterialKey::ALL.into_iter().find(|k| k.keyword() == word) else {
                return self.unknown_word(t, MATERIAL_WORDS, "in a material");
            };
            self.next();
            self.expect(Kind::Equals, "'='", &format!("after '{word}'"))?;
            let v = self.peek();
            let value = if v.is_kw(self.src, "map") {
                self.next();
                self.expect(Kind::LParen, "'('", "after 'map'")?;
                let file = self.file_value("in 'map(...)'")?;
                self.expect(Kind::RParen, "')'", "to close 'map(...)'")?;
                Spanned {
                    span: v.span,
                    value: MaterialValue::Map(file.value),
                }
            } else if key.is_scalar() {
                if v.kind == Kind::LParen {
                    return self.expected("a number or 'map(...)'", &format!("after '{word} ='"));
                }
                let s = self.scalar(&format!("or 'map(...)' after '{word} ='"))?;
                Spanned {
                    span: s.span,
                    value: MaterialValue::Scalar(s.value),
                }
            } else {
                if v.kind != Kind::LParen {
                    return self.expected("'(' or 'map(...)'", &format!("after '{word} ='"));
                }
                let c = self.vec3(&format!("'{word}'"))?;
                Spanned {
                    span: c.span,
                    value: MaterialValue::Color(c.value),
                }
            };
            desc.params.push(MaterialParam {
                key,
                key_span: t.span,
                value,
            });
        }
        Ok(desc)
    }

    // ----- camera and lights ---------------------------------------------------------------

    /// Reads `keyword { attr* }`, calling `attr` for every allowed attribute keyword.
    fn block(
        &mut self,
        what: &str,
        allowed: &[&str],
        mut attr: impl FnMut(&mut Self, Token, &'s str) -> PResult<()>,
    ) -> PResult<Span> {
        let kw = self.next();
        let open = self.expect(Kind::LBrace, "'{'", &format!("after '{what}'"))?;
        let place = format!("in {what}");
        loop {
            self.close_block(open, what)?;
            let t = self.peek();
            match t.kind {
                Kind::RBrace => {
                    self.next();
                    break;
                }
                Kind::Semicolon => {
                    self.next();
                }
                Kind::Word { quoted: false } if allowed.contains(&self.text(t)) => {
                    attr(self, t, self.text(t))?;
                }
                _ => return self.unknown_word(t, allowed, &place),
            }
        }
        Ok(kw.span)
    }

    fn camera(&mut self) -> PResult<CameraDesc> {
        let mut c = CameraDesc {
            span: self.peek().span,
            position: None,
            viewdir: None,
            updir: None,
            look_at: None,
            fov: None,
            aspectratio: None,
            quaternian: None,
        };
        self.block("camera", CAMERA_WORDS, |p, _, key| {
            match key {
                "position" => c.position = Some(p.attr_vec3()?),
                "viewdir" => c.viewdir = Some(p.attr_vec3()?),
                "updir" => c.updir = Some(p.attr_vec3()?),
                "look_at" => c.look_at = Some(p.attr_vec3()?),
                "fov" => c.fov = Some(p.attr_scalar()?),
                "aspectratio" => c.aspectratio = Some(p.attr_scalar()?),
                _ => c.quaternian = Some(p.attr_vec4()?),
            }
            Ok(())
        })?;
        Ok(c)
    }

    /// Lights may not repeat `position`, `color` or `direction` (spec §1.3).
    fn once<T>(&self, slot: &Option<Attr<T>>, t: Token) -> PResult<()> {
        if slot.is_some() {
            return self.error(t, format!("repeated '{}' attribute", self.text(t)));
        }
        Ok(())
    }

    fn point_light(&mut self) -> PResult<PointLightDesc> {
        let mut l = PointLightDesc {
            span: self.peek().span,
            position: None,
            color: None,
            constant: None,
            linear: None,
            quadratic: None,
        };
        self.block("point_light", POINT_LIGHT_WORDS, |p, t, key| {
            match key {
                "position" => {
                    p.once(&l.position, t)?;
                    l.position = Some(p.attr_vec3()?);
                }
                "color" | "colour" => {
                    p.once(&l.color, t)?;
                    l.color = Some(p.attr_vec3()?);
                }
                "constant_attenuation_coeff" => l.constant = Some(p.attr_scalar()?),
                "linear_attenuation_coeff" => l.linear = Some(p.attr_scalar()?),
                _ => l.quadratic = Some(p.attr_scalar()?),
            }
            Ok(())
        })?;
        Ok(l)
    }

    fn directional_light(&mut self) -> PResult<DirectionalLightDesc> {
        let mut l = DirectionalLightDesc {
            span: self.peek().span,
            direction: None,
            color: None,
        };
        self.block("directional_light", DIRECTIONAL_LIGHT_WORDS, |p, t, key| {
            if key == "direction" {
                p.once(&l.direction, t)?;
                l.direction = Some(p.attr_vec3()?);
            } else {
                p.once(&l.color, t)?;
                l.color = Some(p.attr_vec3()?);
            }
            Ok(())
        })?;
        Ok(l)
    }

    fn ambient_light(&mut self) -> PResult<AmbientLightDesc> {
        let mut l = AmbientLightDesc {
            span: self.peek().span,
            color: None,
        };
        self.block("ambient_light", AMBIENT_LIGHT_WORDS, |p, t, _| {
            p.once(&l.color, t)?;
            l.color = Some(p.attr_vec3()?);
            Ok(())
        })?;
        Ok(l)
    }
}

#[cfg(test)]
mod tests;
