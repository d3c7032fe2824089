//! The HTML report of a grading: `index.html` and, per scene, the reference, the student's image
//! and a heat map of their differences, for a TA to read in a browser.
//!
//! Every verdict is shown by its word and a colour (the word alone carries it, for readers who do
//! not tell the colours apart, and on paper); the worst pixel is circled on all three images, and
//! the `raystep step` command that opens it in the stepper is printed beside them. Images are
//! shown enlarged without smoothing, so single pixels stay visible. Files are written with the
//! project's atomic writer: never through a link, never over a scene or a reference.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::{
    Grading, ReferenceSource, SceneResult, Settings, Verdict, format_summary, worst_pixel,
};
use crate::compare::{heat_legend, heat_map};
use crate::files::find_input;
use crate::imageio::{Rgb8Image, write_png_atomic};
use crate::text::printable_path;

/// What the report says about how the student's program was confined.
#[derive(Clone, Debug)]
pub struct Context {
    /// The command as the TA gave it.
    pub command: String,
    /// One line on confinement (`Landlock: ...` or the warning).
    pub confinement: String,
}

/// `text` escaped for HTML.
pub fn html(text: &str) -> String {
    let mut s = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => s.push_str("&amp;"),
            '<' => s.push_str("&lt;"),
            '>' => s.push_str("&gt;"),
            '"' => s.push_str("&quot;"),
            '\'' => s.push_str("&#39;"),
            c => s.push(c),
        }
    }
    s
}

/// A file-name-safe form of a scene name.
fn slug(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '.' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .take(80)
        .collect()
}

/// (background, text) colours of a verdict's badge.
fn colours(v: &Verdict) -> (&'static str, &'static str) {
    match v {
        Verdict::Pass => ("#1a7f37", "#ffffff"),
        Verdict::Fail => ("#cf222e", "#ffffff"),
        Verdict::Crash { .. } => ("#8250df", "#ffffff"),
        Verdict::Timeout { .. } => ("#bc4c00", "#ffffff"),
        Verdict::NoOutput { .. } => ("#57606a", "#ffffff"),
        Verdict::WrongSize { .. } => ("#9a6700", "#ffffff"),
        Verdict::Error { .. } => ("#24292f", "#ffffff"),
    }
}

fn badge(v: &Verdict) -> String {
    let (bg, fg) = colours(v);
    format!(
        "<span class=\"badge\" style=\"background:{bg};color:{fg}\">{}</span>",
        v.word()
    )
}

fn swatch(rgb: [u8; 3]) -> String {
    format!(
        "<span class=\"sw\" style=\"background:rgb({},{},{})\"></span>",
        rgb[0], rgb[1], rgb[2]
    )
}

/// Writes `index.html` and the images into `dir` (created if missing; it must not be a link).
/// `inputs` are files that must not be written over (the scenes, the files they read, the
/// references). Returns the path of `index.html`.
pub fn write_report(
    dir: &Path,
    g: &Grading,
    s: &Settings,
    ctx: &Context,
    inputs: &[PathBuf],
) -> Result<PathBuf, String> {
    let shown = printable_path(dir);
    match std::fs::symlink_metadata(dir) {
        Ok(m) if m.file_type().is_symlink() => {
            return Err(format!(
                "cannot write the report in '{shown}': it is a symbolic link; name the folder itself"
            ));
        }
        Ok(m) if !m.is_dir() => {
            return Err(format!(
                "cannot write the report in '{shown}': not a folder"
            ));
        }
        Ok(_) => {}
        Err(_) => std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create the report folder '{shown}': {e}"))?,
    }
    let check = |p: &Path| -> Result<(), String> {
        match find_input(p, inputs) {
            Some(i) => Err(format!(
                "cannot write '{}': it is '{}', which the grading reads; choose another report folder",
                printable_path(p),
                printable_path(i)
            )),
            None => Ok(()),
        }
    };
    let write_png = |name: &str, img: &Rgb8Image| -> Result<String, String> {
        let p = dir.join(name);
        check(&p)?;
        write_png_atomic(&p, img).map_err(|e| e.to_string())?;
        Ok(name.to_string())
    };

    let (mut problems, mut passes) = (String::new(), String::new());
    let mut overview = String::new();
    for (i, r) in g.results.iter().enumerate() {
        let stem = format!("{:03}-{}", i + 1, slug(&r.name));
        let anchor = format!("s{}", i + 1);
        let mut images = Vec::new();
        if let Some(img) = &r.reference {
            images.push((
                "reference",
                write_png(&format!("{stem}-reference.png"), img)?,
                img.width,
                img.height,
            ));
        }
        if let Some(img) = &r.student {
            images.push((
                "student",
                write_png(&format!("{stem}-student.png"), img)?,
                img.width,
                img.height,
            ));
        }
        if let (Some(reference), Some(c)) = (&r.reference, &r.comparison) {
            let h = heat_map(reference, c);
            images.push((
                "heat map",
                write_png(&format!("{stem}-heat.png"), &h)?,
                h.width,
                h.height,
            ));
        }
        overview_row(&mut overview, r, i + 1, &anchor);
        let section = scene_section(r, s, &anchor, &images);
        if r.verdict.passed() {
            passes.push_str(&section);
        } else {
            problems.push_str(&section);
        }
    }
    // What needs a TA's eyes first; the passes folded away below.
    let mut body = String::new();
    let n_pass = g.results.iter().filter(|r| r.verdict.passed()).count();
    if n_pass < g.results.len() {
        let _ = writeln!(
            body,
            "<h2 class=\"group\">Not passed ({})</h2>",
            g.results.len() - n_pass
        );
        body.push_str(&problems);
    }
    if n_pass > 0 {
        let _ = writeln!(
            body,
            "<details{}><summary class=\"group\">Passed ({n_pass})</summary>",
            if n_pass == g.results.len() {
                " open"
            } else {
                ""
            }
        );
        body.push_str(&passes);
        body.push_str("</details>\n");
    }

    let mut page = String::new();
    let passed = g.results.iter().filter(|r| r.verdict.passed()).count();
    let _ = write!(
        page,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>raystep grade: {passed} of {} passed</title>\n<style>{CSS}</style>\n</head>\n<body>\n",
        g.results.len()
    );
    let _ = writeln!(
        page,
        "<h1>Grading report: {passed} of {} scenes passed</h1>",
        g.results.len()
    );
    let _ = writeln!(
        page,
        "<p class=\"summary\">{}</p>",
        html(&format_summary(g, s))
    );
    let _ = writeln!(page, "<table class=\"settings\">");
    let setting = |page: &mut String, k: &str, v: &str| {
        let _ = writeln!(page, "<tr><th>{}</th><td>{}</td></tr>", html(k), v);
    };
    setting(
        &mut page,
        "student",
        &format!("<code>{}</code>", html(&ctx.command)),
    );
    setting(
        &mut page,
        "scenes",
        &format!("<code>{}</code>", html(&printable_path(&s.scenes))),
    );
    setting(
        &mut page,
        "image",
        &format!(
            "width {} (<code>{{w}}</code>), depth {} (<code>{{d}}</code>)",
            s.width, s.depth
        ),
    );
    setting(
        &mut page,
        "pass",
        &format!(
            "RMS difference on 8-bit values at most {}{}",
            html(&crate::text::number(s.max_rms)),
            if s.neighbourhood {
                "; each pixel compared with the best match in the reference's 3x3 neighbourhood (aliasing forgiven)"
            } else {
                ""
            }
        ),
    );
    setting(
        &mut page,
        "timeout",
        &format!(
            "{} s per scene",
            html(&crate::text::number(s.timeout.as_secs_f64()))
        ),
    );
    setting(&mut page, "confinement", &html(&ctx.confinement));
    if !g.changed.is_empty() {
        let files: Vec<String> = g
            .changed
            .iter()
            .map(|f| format!("<code>{}</code>", html(&printable_path(f))))
            .collect();
        setting(
            &mut page,
            "tampering",
            &format!(
                "<strong>changed while grading:</strong> {}",
                files.join(", ")
            ),
        );
    }
    let _ = writeln!(page, "</table>");
    let legend: Vec<String> = heat_legend()
        .into_iter()
        .map(|(label, rgb)| format!("{} {}", swatch(rgb), html(label)))
        .collect();
    let _ = writeln!(
        page,
        "<p class=\"legend\"><strong>Heat map</strong> (largest channel difference, in levels of 255): {}. \
         The worst pixel is circled on every image.</p>",
        legend.join(" &nbsp; ")
    );
    let _ = writeln!(
        page,
        "<table class=\"overview\">\n<tr><th>#</th><th>scene</th><th>verdict</th><th>RMS</th>\
         <th>identical</th><th>within one level</th><th>max diff</th><th>time</th></tr>\n{overview}</table>"
    );
    page.push_str(&body);
    page.push_str("</body>\n</html>\n");
    let index = dir.join("index.html");
    check(&index)?;
    crate::files::write_bytes_atomic(&index, page.as_bytes()).map_err(|e| e.to_string())?;
    Ok(index)
}

fn overview_row(out: &mut String, r: &SceneResult, n: usize, anchor: &str) {
    let (rms, ident, within, max) = match &r.comparison {
        Some(c) => (
            format!("{:.2}", c.rms()),
            format!("{} %", c.identical_pct()),
            format!("{} %", c.within_one_pct()),
            c.max_diff.to_string(),
        ),
        None => Default::default(),
    };
    let time = r
        .elapsed
        .map_or(String::new(), |e| format!("{:.2} s", e.as_secs_f64()));
    let _ = writeln!(
        out,
        "<tr><td>{n}</td><td><a href=\"#{anchor}\">{}</a></td><td>{}</td><td class=\"num\">{rms}</td>\
         <td class=\"num\">{ident}</td><td class=\"num\">{within}</td><td class=\"num\">{max}</td>\
         <td class=\"num\">{time}</td></tr>",
        html(&r.name),
        badge(&r.verdict)
    );
}

fn scene_section(
    r: &SceneResult,
    s: &Settings,
    anchor: &str,
    images: &[(&str, String, u32, u32)],
) -> String {
    let mut o = String::new();
    let out = &mut o;
    let (bg, _) = colours(&r.verdict);
    let _ = writeln!(
        out,
        "<section id=\"{anchor}\" style=\"border-left-color:{bg}\">\n<h2>{} {}</h2>",
        badge(&r.verdict),
        html(&r.name)
    );
    let _ = writeln!(
        out,
        "<p class=\"why\">{}</p>",
        html(&super::explain(r, s, false))
    );
    if let Some(src) = &r.source {
        let text = match src {
            ReferenceSource::Course(p) => format!(
                "reference: the course's render <code>{}</code>",
                html(&printable_path(p))
            ),
            ReferenceSource::Raystep { note } => match note {
                Some(n) => format!("reference: raystep's own render ({})", html(n)),
                None => "reference: raystep's own render (the course has none for this scene)"
                    .to_string(),
            },
        };
        let _ = writeln!(out, "<p class=\"src\">{text}</p>");
    }
    let worst = worst_pixel(r);
    if let (Some(c), Some((x, y))) = (&r.comparison, worst) {
        let _ = writeln!(
            out,
            "<p class=\"step\">Open the worst pixel in the stepper: <code>{}</code></p>",
            html(&super::step_command(r, s, x, y))
        );
        let _ = writeln!(
            out,
            "<table class=\"worst\"><tr><th>pixel (x,y)</th><th>difference</th><th>reference</th><th>student</th></tr>"
        );
        for p in &c.worst {
            let _ = writeln!(
                out,
                "<tr><td>{},{}</td><td class=\"num\">{}</td><td>{} ({} {} {})</td><td>{} ({} {} {})</td></tr>",
                p.x,
                p.y,
                p.diff,
                swatch(p.a),
                p.a[0],
                p.a[1],
                p.a[2],
                swatch(p.b),
                p.b[0],
                p.b[1],
                p.b[2]
            );
        }
        let _ = writeln!(out, "</table>");
        if let Some(bb) = c.bbox {
            let _ = writeln!(
                out,
                "<p class=\"src\">{} differing pixels, inside x {}..{}, y {}..{}</p>",
                c.differing(),
                bb.x0,
                bb.x1,
                bb.y0,
                bb.y1
            );
        }
    }
    if !images.is_empty() {
        let _ = writeln!(out, "<div class=\"images\">");
        for (caption, file, w, h) in images {
            // Small images are enlarged to about 300 pixels, by a whole factor.
            let scale = (300 / (*w).max(*h).max(1)).clamp(1, 16);
            let (dw, dh) = (w * scale, h * scale);
            let mut marker = String::new();
            if let Some((x, y)) = worst {
                if x < *w && y < *h {
                    let r = (6 * scale).clamp(8, 24);
                    let cx = x * scale + scale / 2;
                    let cy = y * scale + scale / 2;
                    let _ = write!(
                        marker,
                        "<span class=\"ring\" style=\"left:{}px;top:{}px;width:{}px;height:{}px\"></span>",
                        cx as i64 - i64::from(r),
                        cy as i64 - i64::from(r),
                        2 * r,
                        2 * r
                    );
                }
            }
            let _ = writeln!(
                out,
                "<figure><div class=\"frame\" style=\"width:{dw}px;height:{dh}px\">\
                 <img src=\"{}\" width=\"{dw}\" height=\"{dh}\" alt=\"{} of {}\">{marker}</div>\
                 <figcaption>{}{}</figcaption></figure>",
                html(file),
                html(caption),
                html(&r.name),
                html(caption),
                if scale > 1 {
                    format!(" ({w}x{h}, shown x{scale})")
                } else {
                    format!(" ({w}x{h})")
                }
            );
        }
        let _ = writeln!(out, "</div>");
    }
    if let Some(l) = &r.last_line {
        if !matches!(r.verdict, Verdict::Crash { .. }) {
            let _ = writeln!(
                out,
                "<p class=\"src\">last line of stderr: <code>{}</code></p>",
                html(l)
            );
        }
    }
    let _ = writeln!(out, "</section>");
    o
}

const CSS: &str = "
body { font-family: system-ui, -apple-system, 'Segoe UI', sans-serif; margin: 24px; color: #1f2328; max-width: 1200px; }
h1 { font-size: 24px; margin: 0 0 8px; }
h2 { font-size: 18px; margin: 0 0 8px; }
.group { font-size: 20px; font-weight: 700; margin: 24px 0 8px; cursor: pointer; }
code { font-family: ui-monospace, 'DejaVu Sans Mono', monospace; font-size: 13px; background: #f6f8fa; padding: 1px 4px; border-radius: 4px; }
.summary { font-size: 15px; }
table { border-collapse: collapse; margin: 8px 0 16px; font-size: 14px; }
th, td { text-align: left; padding: 4px 10px; border-bottom: 1px solid #d0d7de; vertical-align: middle; }
table.settings th { color: #57606a; font-weight: normal; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
.badge { display: inline-block; min-width: 86px; text-align: center; font-weight: 700; font-size: 13px; letter-spacing: 0.03em; padding: 2px 8px; border-radius: 4px; }
section { border-left: 6px solid #d0d7de; padding: 8px 16px; margin: 20px 0; background: #fcfcfd; }
.why { font-size: 14px; margin: 4px 0; }
.src, .step, .legend { font-size: 13px; color: #3d444d; margin: 4px 0; }
.sw { display: inline-block; width: 12px; height: 12px; border: 1px solid #8c959f; vertical-align: -1px; }
.images { display: flex; flex-wrap: wrap; gap: 16px; margin-top: 8px; }
figure { margin: 0; }
figcaption { font-size: 13px; color: #57606a; text-align: center; margin-top: 4px; }
.frame { position: relative; background: #000; }
.frame img { image-rendering: pixelated; image-rendering: crisp-edges; display: block; }
.ring { position: absolute; box-sizing: border-box; border: 2px solid #00e5ff; border-radius: 50%; box-shadow: 0 0 0 1px #000; pointer-events: none; }
";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_escaped_and_names_are_safe() {
        assert_eq!(
            html("<a href=\"x\">&'"),
            "&lt;a href=&quot;x&quot;&gt;&amp;&#39;"
        );
        assert_eq!(slug("more/a b<c>.ray"), "more_a_b_c_.ray");
    }
}
