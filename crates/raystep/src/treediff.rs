//! Comparing two ray trees (`raystep-raytree/1` JSON) node by node, for `raystep tree-diff`.
//!
//! Nodes are matched by id (`0`, `0.L1`, `0.T.R`, ...), not by position, so a tree that casts its
//! shadow rays after its reflections still matches. Only the fields both files have at a node are
//! compared, which is what lets a student's tracer that records the documented subset
//! (`docs/raytree-student.md`) be compared with raystep's full dump. One field is treated apart:
//! a file that records a `hit` anywhere is taken to record every hit, so a node with a `hit` in
//! one file and none in the other (a hit against a miss) differs (shadow rays excepted: they
//! record the surfaces they cross instead).
//!
//! Numbers agree when `|a - b| <= tol` or `|a - b| <= tol * max(|a|, |b|)` (absolute near zero,
//! relative for large values); `null` (a non-finite number in raystep's dumps) equals only
//! `null`. Strings and booleans must be equal, arrays must have the same length; objects are
//! compared on the keys both have. A vector is reported whole.

use std::collections::{BTreeSet, HashMap};
use std::fmt::Write as _;
use std::path::Path;

use serde_json::{Map, Value};

use crate::text::{printable, printable_path};

/// The schema name both files must carry.
pub const SCHEMA: &str = "raystep-raytree/1";

/// The largest tree file read: a 20,000-ray dump of raystep's (its limit) is about 40 MB.
pub const MAX_TREE_BYTES: u64 = 256 << 20;

/// The default tolerance.
pub const DEFAULT_TOLERANCE: f64 = 1e-6;

/// At most this many differing nodes and missing or extra ids are listed in a report.
pub const MAX_LISTED: usize = 20;

/// Fields holding a vector of three numbers in the student subset, checked on reading.
const VEC3_FIELDS: [&str; 3] = ["origin", "direction", "color"];
const HIT_VEC3_FIELDS: [&str; 3] = ["point", "shading_normal", "geometric_normal"];

/// A file that is not a ray tree; the message is one line naming the file.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct BadTree(pub String);

/// One node of a tree, in evaluation order.
#[derive(Debug)]
struct Flat<'a> {
    id: &'a str,
    fields: &'a Map<String, Value>,
}

/// A difference at one node.
#[derive(Debug, Clone, PartialEq)]
pub enum Difference {
    /// A field differs: its path (`direction`, `hit.t`, `lights[0].N_dot_L`) and both values.
    Field {
        /// The node's id.
        id: String,
        /// The node's ray kind in A.
        kind: String,
        /// The field's path.
        field: String,
        /// Its value in A.
        a: Value,
        /// Its value in B.
        b: Value,
    },
    /// B has no node with this id.
    Missing {
        /// The node's id in A.
        id: String,
        /// Its ray kind.
        kind: String,
    },
}

impl Difference {
    /// The id of the node the difference is at.
    pub fn id(&self) -> &str {
        match self {
            Difference::Field { id, .. } | Difference::Missing { id, .. } => id,
        }
    }
}

/// The result of [`diff_trees`].
#[derive(Debug, Clone, PartialEq)]
pub struct TreeDiff {
    /// The largest difference of two numbers taken as equal.
    pub tolerance: f64,
    /// Nodes in both trees.
    pub compared: usize,
    /// The fields compared at one node or more (`color`, `hit.t`, ...), sorted.
    pub fields: BTreeSet<String>,
    /// Top-level fields that differ (`pixel`, `image`, ...), as differences of node `""`.
    pub top: Vec<Difference>,
    /// In A's evaluation order: the first differing field of each node that differs, and the
    /// nodes missing from B.
    pub nodes: Vec<Difference>,
    /// Ids of B's nodes that A does not have, in B's evaluation order.
    pub extra: Vec<String>,
}

impl TreeDiff {
    /// True when the trees agree within the tolerance.
    pub fn agree(&self) -> bool {
        self.top.is_empty() && self.nodes.is_empty() && self.extra.is_empty()
    }

    /// The first difference in evaluation order (top-level fields first).
    pub fn first(&self) -> Option<&Difference> {
        self.top.first().or(self.nodes.first())
    }
}

/// Reads and checks a tree file: bounded size, JSON, `"schema": "raystep-raytree/1"`, nodes with
/// string ids and kinds, children arrays, unique ids, vectors of three numbers.
pub fn read_tree(path: &Path) -> Result<Value, BadTree> {
    let name = printable_path(path);
    let bytes = crate::files::read_input(path, MAX_TREE_BYTES)
        .map_err(|e| BadTree(format!("cannot read '{name}': {}", crate::text::tidy(&e))))?;
    let v: Value = serde_json::from_slice(&bytes).map_err(|e| {
        BadTree(format!(
            "'{name}' is not JSON: {}",
            crate::text::tidy(&e.to_string())
        ))
    })?;
    check_tree(&v).map_err(|e| BadTree(format!("'{name}' is not a ray tree: {e}")))?;
    Ok(v)
}

/// What [`read_tree`] checks, on a parsed document; the error says what is wrong.
pub fn check_tree(v: &Value) -> Result<(), String> {
    let top = v.as_object().ok_or("the document is not a JSON object")?;
    match top.get("schema") {
        Some(Value::String(s)) if s == SCHEMA => {}
        Some(other) => {
            return Err(format!("\"schema\" is {}, not \"{SCHEMA}\"", short(other)));
        }
        None => return Err(format!("no \"schema\": \"{SCHEMA}\"")),
    }
    match top.get("root") {
        None => Err("no \"root\" node".into()),
        Some(Value::Null) => Ok(()),
        Some(root) => {
            let mut seen = HashMap::new();
            flatten(root, &mut Vec::new(), &mut seen).map(|_| ())
        }
    }
}

/// The nodes under `node` in evaluation order (pre-order, children in order), checked.
fn flatten<'a>(
    node: &'a Value,
    out: &mut Vec<Flat<'a>>,
    seen: &mut HashMap<&'a str, ()>,
) -> Result<(), String> {
    let fields = node
        .as_object()
        .ok_or_else(|| format!("a node is {}, not an object", short(node)))?;
    let id = match fields.get("id") {
        Some(Value::String(s)) => s.as_str(),
        _ => return Err("a node has no string \"id\"".into()),
    };
    let at = || format!("node '{}'", printable(id));
    if !matches!(fields.get("kind"), Some(Value::String(_))) {
        return Err(format!("{} has no string \"kind\"", at()));
    }
    if seen.insert(id, ()).is_some() {
        return Err(format!("two nodes have the id '{}'", printable(id)));
    }
    for f in VEC3_FIELDS {
        if let Some(v) = fields.get(f) {
            check_vec3(v).map_err(|e| format!("{}: \"{f}\" {e}", at()))?;
        }
    }
    if let Some(hit) = fields.get("hit") {
        let hit = match hit {
            Value::Null => None,
            Value::Object(h) => Some(h),
            other => {
                return Err(format!("{}: \"hit\" is {}", at(), short(other)));
            }
        };
        for (f, v) in hit.into_iter().flatten() {
            if HIT_VEC3_FIELDS.contains(&f.as_str()) {
                check_vec3(v).map_err(|e| format!("{}: \"hit.{f}\" {e}", at()))?;
            }
            if f == "t" && !(v.is_number() || v.is_null()) {
                return Err(format!("{}: \"hit.t\" is {}", at(), short(v)));
            }
        }
    }
    out.push(Flat { id, fields });
    match fields.get("children") {
        None => Ok(()),
        Some(Value::Array(children)) => {
            for c in children {
                flatten(c, out, seen)?;
            }
            Ok(())
        }
        Some(other) => Err(format!(
            "{}: \"children\" is {}, not an array",
            at(),
            short(other)
        )),
    }
}

fn check_vec3(v: &Value) -> Result<(), String> {
    match v {
        Value::Array(a) if a.len() == 3 && a.iter().all(|x| x.is_number() || x.is_null()) => Ok(()),
        Value::Null => Ok(()),
        other => Err(format!("is {}, not an array of 3 numbers", short(other))),
    }
}

/// A value for a message, at most about 80 characters.
fn short(v: &Value) -> String {
    let s = v.to_string();
    if s.chars().count() > 80 {
        let cut: String = s.chars().take(77).collect();
        format!("{}...", printable(&cut))
    } else {
        printable(&s).into_owned()
    }
}

/// Compares tree `b` with tree `a` (both checked by [`check_tree`]).
///
/// # Errors
/// When either document does not pass [`check_tree`].
pub fn diff_trees(a: &Value, b: &Value, tolerance: f64) -> Result<TreeDiff, String> {
    check_tree(a).map_err(|e| format!("A is not a ray tree: {e}"))?;
    check_tree(b).map_err(|e| format!("B is not a ray tree: {e}"))?;
    fn nodes(v: &Value) -> Vec<Flat<'_>> {
        let mut out = Vec::new();
        if let Some(root) = v.get("root").filter(|r| !r.is_null()) {
            flatten(root, &mut out, &mut HashMap::new()).expect("checked");
        }
        out
    }
    let (na, nb) = (nodes(a), nodes(b));
    let by_id: HashMap<&str, &Flat> = nb.iter().map(|n| (n.id, n)).collect();
    let in_a: HashMap<&str, ()> = na.iter().map(|n| (n.id, ())).collect();
    let records_hits = |ns: &[Flat]| ns.iter().any(|n| has_hit(n.fields));
    let hits = records_hits(&na) && records_hits(&nb);

    let mut d = TreeDiff {
        tolerance,
        compared: 0,
        fields: BTreeSet::new(),
        top: Vec::new(),
        nodes: Vec::new(),
        extra: nb
            .iter()
            .filter(|n| !in_a.contains_key(n.id))
            .map(|n| n.id.to_string())
            .collect(),
    };
    let (ta, tb) = (
        a.as_object().expect("checked"),
        b.as_object().expect("checked"),
    );
    // What the tree is of first, then what it came to.
    let rank = |k: &str| {
        [
            "pixel",
            "course_ij",
            "image",
            "depth",
            "epsilon",
            "color",
            "rgb8",
        ]
        .iter()
        .position(|&x| x == k)
        .unwrap_or(usize::MAX)
    };
    let mut keys: Vec<(&String, &Value)> = ta.iter().collect();
    keys.sort_by_key(|(k, _)| (rank(k), k.as_str()));
    for (k, va) in keys {
        if matches!(k.as_str(), "schema" | "scene" | "root") {
            continue;
        }
        if let Some(vb) = tb.get(k) {
            if let Some((field, a, b)) = compare(k, va, vb, tolerance) {
                d.top.push(Difference::Field {
                    id: String::new(),
                    kind: "top level".into(),
                    field,
                    a,
                    b,
                });
            }
        }
    }
    for n in &na {
        let kind = n.fields["kind"].as_str().unwrap_or("").to_string();
        let Some(m) = by_id.get(n.id) else {
            d.nodes.push(Difference::Missing {
                id: n.id.to_string(),
                kind,
            });
            continue;
        };
        d.compared += 1;
        if let Some(diff) = compare_nodes(n.fields, m.fields, hits, tolerance, &mut d.fields) {
            let (field, a, b) = diff;
            d.nodes.push(Difference::Field {
                id: n.id.to_string(),
                kind,
                field,
                a,
                b,
            });
        }
    }
    Ok(d)
}

fn has_hit(fields: &Map<String, Value>) -> bool {
    fields.get("hit").is_some_and(|h| !h.is_null())
}

/// The first differing field of two nodes; records the compared field names in `seen`.
fn compare_nodes(
    a: &Map<String, Value>,
    b: &Map<String, Value>,
    hits: bool,
    tol: f64,
    seen: &mut BTreeSet<String>,
) -> Option<(String, Value, Value)> {
    // Fields in a fixed, readable order: what the ray is, then what it hit, then the rest.
    let order = |k: &str| match k {
        "kind" => 0,
        "light" => 1,
        "origin" => 2,
        "direction" => 3,
        "hit" => 4,
        "color" => 6,
        _ => 5,
    };
    let mut keys: Vec<&str> = a
        .keys()
        .map(String::as_str)
        .filter(|k| !matches!(*k, "id" | "children"))
        .collect();
    if !a.contains_key("hit") && b.contains_key("hit") {
        keys.push("hit");
    }
    keys.sort_by_key(|k| (order(k), *k));
    let mut first = None;
    for k in keys {
        let (va, vb) = (a.get(k), b.get(k));
        // Shadow rays record the surfaces they cross, not a hit.
        let shadow = a.get("kind").and_then(Value::as_str) == Some("shadow");
        if k == "hit" && hits && !shadow && has_hit(a) != has_hit(b) {
            seen.insert("hit".into());
            first = first.or_else(|| {
                let or_null = |v: Option<&Value>| v.cloned().unwrap_or(Value::Null);
                Some(("hit".into(), or_null(va), or_null(vb)))
            });
            continue;
        }
        let (Some(va), Some(vb)) = (va, vb) else {
            continue;
        };
        match (k, va, vb) {
            ("hit", Value::Object(ha), Value::Object(hb)) => {
                for (hk, hv) in ha {
                    if let Some(hw) = hb.get(hk) {
                        seen.insert(format!("hit.{hk}"));
                        let path = format!("hit.{hk}");
                        if first.is_none() {
                            first = compare(&path, hv, hw, tol);
                        }
                    }
                }
            }
            _ => {
                seen.insert(k.to_string());
                if first.is_none() {
                    first = compare(k, va, vb, tol);
                }
            }
        }
    }
    first
}

/// Whether two numbers agree within `tol` (absolute near zero, relative for large values).
pub fn close(a: f64, b: f64, tol: f64) -> bool {
    if a == b {
        return true;
    }
    let d = (a - b).abs();
    d <= tol || d <= tol * a.abs().max(b.abs())
}

/// The first place where `a` and `b` differ, as (path, value in A, value in B).
fn compare(path: &str, a: &Value, b: &Value, tol: f64) -> Option<(String, Value, Value)> {
    let differ = || Some((path.to_string(), a.clone(), b.clone()));
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64()?, y.as_f64()?);
            if close(x, y, tol) { None } else { differ() }
        }
        (Value::Array(xs), Value::Array(ys)) => {
            if xs.len() != ys.len() {
                return differ();
            }
            let scalars = |v: &[Value]| v.iter().all(|e| e.is_number() || e.is_null());
            if scalars(xs) && scalars(ys) {
                // A vector: reported whole.
                let same = xs
                    .iter()
                    .zip(ys)
                    .all(|(x, y)| compare(path, x, y, tol).is_none());
                return if same { None } else { differ() };
            }
            xs.iter()
                .zip(ys)
                .enumerate()
                .find_map(|(i, (x, y))| compare(&format!("{path}[{i}]"), x, y, tol))
        }
        (Value::Object(xs), Value::Object(ys)) => xs.iter().find_map(|(k, x)| {
            ys.get(k)
                .and_then(|y| compare(&format!("{path}.{k}"), x, y, tol))
        }),
        _ if a == b => None,
        _ => differ(),
    }
}

/// A value for the report: numbers as JSON writes them, a hit as `hit t=...`, no hit as `none`.
fn shown(field: &str, v: &Value) -> String {
    match v {
        Value::Null if field == "hit" => "none (a miss)".into(),
        Value::Object(h) if field == "hit" => match h.get("t") {
            Some(t) => format!("a hit at t={t}"),
            None => "a hit".into(),
        },
        other => short(other),
    }
}

/// The report: one line when the trees agree; otherwise the counts, the first difference, every
/// differing node (at most [`MAX_LISTED`]) and the missing and extra ids. `a_name` and `b_name`
/// say which file is A and which B.
pub fn format_report(d: &TreeDiff, a_name: &str, b_name: &str) -> String {
    let mut s = String::new();
    let tol = crate::text::number(d.tolerance);
    let fields = if d.fields.is_empty() {
        "none".to_string()
    } else {
        d.fields.iter().cloned().collect::<Vec<_>>().join(", ")
    };
    if d.agree() {
        let _ = writeln!(
            s,
            "trees agree within tolerance {tol}: {} nodes compared on {fields}",
            d.compared
        );
        return s;
    }
    let missing = d
        .nodes
        .iter()
        .filter(|n| matches!(n, Difference::Missing { .. }))
        .count();
    let differing = d.nodes.len() - missing;
    let _ = writeln!(
        s,
        "trees differ (tolerance {tol}): {differing} of {} nodes differ, {missing} missing from B, {} extra in B{}",
        d.compared,
        d.extra.len(),
        if d.top.is_empty() {
            String::new()
        } else {
            format!(", {} top-level fields differ", d.top.len())
        }
    );
    let _ = writeln!(s, "A = {a_name}, B = {b_name}");
    let line = |diff: &Difference| match diff {
        Difference::Field {
            id,
            kind,
            field,
            a,
            b,
        } => {
            let at = if id.is_empty() {
                "top level".to_string()
            } else {
                format!("node {} ({kind})", printable(id))
            };
            format!("{at}: {field}: A {} B {}", shown(field, a), shown(field, b))
        }
        Difference::Missing { id, kind } => {
            format!("node {} ({kind}) is missing from B", printable(id))
        }
    };
    if let Some(f) = d.first() {
        let _ = writeln!(s, "first difference: {}", line(f));
    }
    let all: Vec<&Difference> = d
        .top
        .iter()
        .chain(&d.nodes)
        .filter(|n| matches!(n, Difference::Field { .. }))
        .collect();
    if all.len() > 1 {
        for diff in all.iter().take(MAX_LISTED) {
            let _ = writeln!(s, "  {}", line(diff));
        }
        if all.len() > MAX_LISTED {
            let _ = writeln!(s, "  ... and {} more", all.len() - MAX_LISTED);
        }
    }
    let ids = |v: Vec<&str>| {
        let n = v.len();
        let mut l: Vec<String> = v
            .into_iter()
            .take(MAX_LISTED)
            .map(|i| printable(i).into_owned())
            .collect();
        if n > MAX_LISTED {
            l.push(format!("... and {} more", n - MAX_LISTED));
        }
        l.join(", ")
    };
    if missing > 0 {
        let m: Vec<&str> = d
            .nodes
            .iter()
            .filter(|n| matches!(n, Difference::Missing { .. }))
            .map(|n| n.id())
            .collect();
        let _ = writeln!(s, "missing from B: {}", ids(m));
    }
    if !d.extra.is_empty() {
        let _ = writeln!(
            s,
            "extra in B: {}",
            ids(d.extra.iter().map(String::as_str).collect())
        );
    }
    let _ = writeln!(s, "compared on: {fields}");
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    /// A three-node tree: primary, its shadow ray, its reflection (a miss).
    fn tree() -> Value {
        json!({
            "schema": SCHEMA, "pixel": [3, 4],
            "root": {
                "id": "0", "kind": "primary", "origin": [0.0, 0.0, 4.0], "direction": [0.0, 0.0, -1.0],
                "hit": {"t": 3.0, "point": [0.0, 0.0, 1.0], "shading_normal": [0.0, 0.0, 1.0]},
                "color": [0.5, 0.25, 0.125],
                "children": [
                    {"id": "0.L1", "kind": "shadow", "light": 1, "origin": [0.0, 0.0, 1.0],
                     "direction": [0.6, 0.0, 0.8], "color": [1.0, 1.0, 1.0], "children": []},
                    {"id": "0.R", "kind": "reflected", "origin": [0.0, 0.0, 1.0],
                     "direction": [0.0, 0.0, 1.0], "color": [0.0, 0.0, 0.0], "children": []}
                ]
            }
        })
    }

    #[test]
    fn equal_trees_agree_and_name_the_fields_compared() {
        let d = diff_trees(&tree(), &tree(), DEFAULT_TOLERANCE).unwrap();
        assert!(d.agree(), "{d:?}");
        assert_eq!(d.compared, 3);
        let f: Vec<&str> = d.fields.iter().map(String::as_str).collect();
        assert_eq!(
            f,
            [
                "color",
                "direction",
                "hit.point",
                "hit.shading_normal",
                "hit.t",
                "kind",
                "light",
                "origin"
            ]
        );
        let r = format_report(&d, "a", "b");
        assert!(
            r.starts_with("trees agree within tolerance 0.000001: 3 nodes"),
            "{r}"
        );
    }

    #[test]
    fn a_nudge_within_the_tolerance_agrees_and_beyond_it_is_named() {
        let mut b = tree();
        b["root"]["children"][1]["direction"][2] = json!(1.0 + 5e-7);
        assert!(diff_trees(&tree(), &b, 1e-6).unwrap().agree());
        b["root"]["children"][1]["direction"][2] = json!(1.0 + 2e-6);
        let d = diff_trees(&tree(), &b, 1e-6).unwrap();
        assert_eq!(
            d.first(),
            Some(&Difference::Field {
                id: "0.R".into(),
                kind: "reflected".into(),
                field: "direction".into(),
                a: json!([0.0, 0.0, 1.0]),
                b: json!([0.0, 0.0, 1.000002]),
            })
        );
        let r = format_report(&d, "a.json", "b.json");
        assert!(
            r.contains(
                "first difference: node 0.R (reflected): direction: A [0.0,0.0,1.0] B [0.0,0.0,1.000002]"
            ),
            "{r}"
        );
        // Relative for large values: 1e6 + 0.5 is within 1e-6 of 1e6, 1 + 0.5 is not.
        assert!(close(1e6, 1e6 + 0.5, 1e-6));
        assert!(!close(1.0, 1.5, 1e-6));
        assert!(close(0.0, 1e-7, 1e-6));
        assert!(!close(0.0, 2e-6, 1e-6));
    }

    #[test]
    fn the_first_difference_is_in_evaluation_order() {
        // Both the shadow ray (first) and the reflection (second) differ.
        let mut b = tree();
        b["root"]["children"][0]["color"] = json!([0.0, 0.0, 0.0]);
        b["root"]["children"][1]["origin"] = json!([9.0, 0.0, 1.0]);
        let d = diff_trees(&tree(), &b, 1e-6).unwrap();
        let ids: Vec<&str> = d.nodes.iter().map(Difference::id).collect();
        assert_eq!(ids, ["0.L1", "0.R"]);
        assert_eq!(d.first().unwrap().id(), "0.L1");
        // Within a node, what the ray is comes before what it returns.
        let mut c = tree();
        c["root"]["color"] = json!([0.0, 0.0, 0.0]);
        c["root"]["direction"] = json!([0.0, 1.0, 0.0]);
        let d = diff_trees(&tree(), &c, 1e-6).unwrap();
        assert!(
            matches!(d.first(), Some(Difference::Field { field, .. }) if field == "direction"),
            "{d:?}"
        );
    }

    #[test]
    fn deeper_and_shallower_trees_name_missing_and_extra_nodes() {
        let mut deeper = tree();
        deeper["root"]["children"][1]["children"] = json!([
            {"id": "0.R.R", "kind": "reflected", "children": [
                {"id": "0.R.R.L1", "kind": "shadow", "children": []}]}
        ]);
        let d = diff_trees(&tree(), &deeper, 1e-6).unwrap();
        assert!(!d.agree());
        assert_eq!(d.extra, ["0.R.R", "0.R.R.L1"]);
        assert!(d.nodes.is_empty());
        let r = format_report(&d, "a", "b");
        assert!(r.contains("extra in B: 0.R.R, 0.R.R.L1"), "{r}");
        // The other way round they are missing, and come first in evaluation order.
        let d = diff_trees(&deeper, &tree(), 1e-6).unwrap();
        let missing: Vec<&str> = d.nodes.iter().map(Difference::id).collect();
        assert_eq!(missing, ["0.R.R", "0.R.R.L1"]);
        assert!(d.extra.is_empty());
        let r = format_report(&d, "a", "b");
        assert!(
            r.contains("first difference: node 0.R.R (reflected) is missing from B"),
            "{r}"
        );
        assert!(r.contains("missing from B: 0.R.R, 0.R.R.L1"), "{r}");
    }

    #[test]
    fn only_shared_fields_are_compared_but_a_missed_hit_differs() {
        // B records ids, kinds and directions only: the same tree.
        let mut b = tree();
        strip(&mut b["root"], &["origin", "hit", "color"]);
        let d = diff_trees(&tree(), &b, 1e-6).unwrap();
        assert!(d.agree(), "{d:?}");
        assert!(!d.fields.contains("color"));
        // B records hits but its primary ray missed.
        let mut b = tree();
        b["root"]["children"][1]["hit"] = json!({"t": 1.0});
        b["root"].as_object_mut().unwrap().remove("hit");
        let d = diff_trees(&tree(), &b, 1e-6).unwrap();
        let r = format_report(&d, "a", "b");
        assert!(
            r.contains("first difference: node 0 (primary): hit: A a hit at t=3.0 B none (a miss)"),
            "{r}"
        );
        // And a reflected ray that hit in B but missed in A.
        assert!(
            r.contains("node 0.R (reflected): hit: A none (a miss) B a hit at t=1.0"),
            "{r}"
        );
    }

    fn strip(node: &mut Value, keys: &[&str]) {
        let o = node.as_object_mut().unwrap();
        for k in keys {
            o.remove(*k);
        }
        if let Some(Value::Array(cs)) = o.get_mut("children") {
            for c in cs {
                strip(c, keys);
            }
        }
    }

    #[test]
    fn top_level_fields_are_compared_and_the_scene_name_is_not() {
        let mut b = tree();
        b["pixel"] = json!([3, 5]);
        b["scene"] = json!("elsewhere.ray");
        let d = diff_trees(&tree(), &b, 1e-6).unwrap();
        let r = format_report(&d, "a", "b");
        assert!(
            r.contains("first difference: top level: pixel: A [3,4] B [3,5]"),
            "{r}"
        );
    }

    #[test]
    fn bad_trees_are_refused_with_a_reason() {
        let bad = [
            (json!([1]), "not a JSON object"),
            (json!({"root": null}), "no \"schema\""),
            (json!({"schema": "x", "root": null}), "\"schema\" is \"x\""),
            (json!({"schema": SCHEMA}), "no \"root\""),
            (
                json!({"schema": SCHEMA, "root": {"kind": "primary"}}),
                "no string \"id\"",
            ),
            (
                json!({"schema": SCHEMA, "root": {"id": "0"}}),
                "no string \"kind\"",
            ),
            (
                json!({"schema": SCHEMA, "root": {"id": "0", "kind": "primary", "children": 3}}),
                "\"children\" is 3, not an array",
            ),
            (
                json!({"schema": SCHEMA, "root": {"id": "0", "kind": "primary", "children": [
                    {"id": "0", "kind": "shadow"}]}}),
                "two nodes have the id '0'",
            ),
            (
                json!({"schema": SCHEMA, "root": {"id": "0", "kind": "primary", "origin": [1, 2]}}),
                "\"origin\" is [1,2], not an array of 3 numbers",
            ),
            (
                json!({"schema": SCHEMA, "root": {"id": "0", "kind": "primary", "hit": {"t": "far"}}}),
                "\"hit.t\" is \"far\"",
            ),
        ];
        for (v, want) in bad {
            let e = check_tree(&v).unwrap_err();
            assert!(e.contains(want), "{e:?} should contain {want:?}");
        }
        assert!(check_tree(&tree()).is_ok());
        assert!(check_tree(&json!({"schema": SCHEMA, "root": null})).is_ok());
    }
}
