//! Word wrap for the panes' prose (lesson text, diagram notes).

/// Greedy word wrap to `width` columns (a word longer than the line is cut).
pub fn wrap(text: &str, width: usize) -> Vec<String> {
    let width = width.max(1);
    let mut out = Vec::new();
    let mut line = String::new();
    for word in text.split_whitespace() {
        let mut word = word.to_string();
        loop {
            let (lw, ww) = (line.chars().count(), word.chars().count());
            if lw > 0 && lw + 1 + ww <= width {
                line.push(' ');
                line.push_str(&word);
                break;
            }
            if lw > 0 {
                out.push(std::mem::take(&mut line));
            }
            if ww <= width {
                line = word;
                break;
            }
            let cut: String = word.chars().take(width).collect();
            word = word.chars().skip(width).collect();
            out.push(cut);
        }
    }
    if !line.is_empty() || out.is_empty() {
        out.push(line);
    }
    out
}

/// Text as paragraphs (blank lines separate them; single line breaks are reflowed), wrapped.
pub fn paragraphs(text: &str, width: usize) -> Vec<String> {
    let mut out = Vec::new();
    for (i, para) in text.trim().split("\n\n").enumerate() {
        if i > 0 {
            out.push(String::new());
        }
        out.extend(wrap(para, width));
    }
    out
}
