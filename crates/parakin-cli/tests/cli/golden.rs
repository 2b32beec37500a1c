//! Golden files: fingerprints of an output's bytes, summaries of what a plot shows, and their
//! comparison with a golden file, line by line.

use std::path::Path;

/// FNV-1a, 64 bits: a fingerprint of a file's bytes.
pub fn fingerprint(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3))
}

/// What an SVG plot shows, as lines of text to compare with a golden file: what the SVG writer
/// does not decide by itself (attribute order, how it spells a number, where it breaks lines) is
/// left out, and a curve, a label or an axis that moves changes a line.
///
/// The first line is the size (px) and the viewBox. Then the texts, in the order drawn, each with
/// its position [px], font size [px], anchor and rotation; consecutive texts of one style at one x
/// (a vertical axis's tick labels, a legend) or one y (a horizontal axis's) share a line, each text
/// with its other coordinate. Then the shapes, in the order drawn: a polyline, polygon or path of
/// more than two points is a series, on a line of its own with its point count, its extent (the
/// range of its x and of its y), the mean of its points (which a curve moved within its extent
/// moves), its length (which a curve reshaped there changes, even by a bump of a few px at one
/// point) and its first and last point; the others (grid lines, axes and ticks, legend boxes and
/// swatches, dashes) are counted in runs of one element and style, with the run's extent. Every
/// coordinate is in px (the viewBox's units over its scale) to 0.1 px, every style attribute by
/// name in a fixed order.
pub fn plot_summary(svg: &str) -> Vec<String> {
    let elements = parse(svg);
    let root = elements.iter().find(|e| e.tag == "svg").expect("an <svg> element");
    let width = root.number("width").unwrap_or(1.0);
    let view: Vec<f64> = root.get("viewBox").map(numbers).unwrap_or_default();
    let scale = if view.len() == 4 { view[2] / width } else { 1.0 };
    let px = |v: f64| {
        let s = format!("{:.1}", v / scale);
        if s == "-0.0" { "0.0".to_string() } else { s }
    };
    let mut lines = vec![format!(
        "svg {} x {} px, viewBox {}",
        root.get("width").unwrap_or("?"),
        root.get("height").unwrap_or("?"),
        view.iter().map(|v| format!("{v}")).collect::<Vec<_>>().join(" ")
    )];

    // the texts, a run of one style at one x or one y on a line
    struct Text {
        content: String,
        x: String,
        y: String,
        style: String,
    }
    let texts: Vec<Text> = elements
        .iter()
        .filter(|e| e.tag == "text")
        .map(|e| {
            let mut style = vec![
                format!("{} px", px(e.number("font-size").unwrap_or(f64::NAN))),
                e.get("text-anchor").unwrap_or("start").to_string(),
            ];
            match e.get("transform") {
                Some(t) if t.starts_with("rotate(") && !numbers(t).is_empty() => {
                    style.push(format!("rotate {}", numbers(t)[0]));
                }
                Some(t) => style.push(format!("transform {t}")),
                None => {}
            }
            if let Some(fill) = e.get("fill").map(str::to_uppercase).filter(|f| f != "#000000") {
                style.push(format!("fill {fill}"));
            }
            Text {
                content: e.text.clone(),
                x: px(e.number("x").unwrap_or(0.0)),
                y: px(e.number("y").unwrap_or(0.0)),
                style: style.join(", "),
            }
        })
        .collect();
    let mut i = 0;
    while i < texts.len() {
        let t = &texts[i];
        let same =
            |u: &Text, column: bool| u.style == t.style && if column { u.x == t.x } else { u.y == t.y };
        let column = texts.get(i + 1).is_some_and(|u| same(u, true));
        let row = !column && texts.get(i + 1).is_some_and(|u| same(u, false));
        if column || row {
            let n = texts[i..].iter().take_while(|u| same(u, column)).count();
            let items: Vec<String> = texts[i..i + n]
                .iter()
                .map(|u| {
                    if column {
                        format!("{:?} y {}", u.content, u.y)
                    } else {
                        format!("{:?} x {}", u.content, u.x)
                    }
                })
                .collect();
            let at = if column { format!("x {}", t.x) } else { format!("y {}", t.y) };
            lines.push(format!("{n} texts at {at} ({}): {}", t.style, items.join(", ")));
            i += n;
        } else {
            lines.push(format!("text {:?} at ({}, {}) ({})", t.content, t.x, t.y, t.style));
            i += 1;
        }
    }

    // the shapes: each series on its line, the rest in runs of one element and style
    const STYLE: [&str; 8] = [
        "fill",
        "fill-opacity",
        "opacity",
        "stroke",
        "stroke-dasharray",
        "stroke-opacity",
        "stroke-width",
        "r",
    ];
    let extent = |points: &[(f64, f64)]| {
        let range = |c: fn(&(f64, f64)) -> f64| {
            let (lo, hi) = points
                .iter()
                .map(c)
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
            format!("{}..{}", px(lo), px(hi))
        };
        if points.is_empty() {
            "no points".to_string()
        } else {
            format!("x {}, y {}", range(|p| p.0), range(|p| p.1))
        }
    };
    // a run: the tag, the points of each (for a polyline, polygon or path), the style, how many
    // and all their points
    type Run = (String, Option<usize>, String, usize, Vec<(f64, f64)>);
    let flush = |run: &mut Option<Run>, lines: &mut Vec<String>| {
        if let Some((tag, each, style, n, points)) = run.take() {
            let plural = if n == 1 { "" } else { "s" };
            let each = each.map_or(String::new(), |k| format!(" of {k} points"));
            lines.push(format!("{n} {tag}{plural}{each}, {}: {style}", extent(&points)));
        }
    };
    let mut run: Option<Run> = None;
    for e in elements.iter().filter(|e| !matches!(e.tag.as_str(), "svg" | "text" | "g" | "defs")) {
        let style: Vec<String> = STYLE
            .iter()
            .filter_map(|k| e.get(k).map(|v| (k, v)))
            .map(|(k, v)| match (*k, v.parse::<f64>()) {
                ("stroke-width" | "r", Ok(w)) => format!("{k} {}", px(w)),
                (_, Ok(n)) => format!("{k} {n}"),
                _ if v.starts_with('#') => format!("{k} {}", v.to_uppercase()),
                _ => format!("{k} {v}"),
            })
            .collect();
        let style = style.join(", ");
        let points = e.points();
        let drawn = matches!(e.tag.as_str(), "polyline" | "polygon" | "path");
        if drawn && points.len() > 2 {
            flush(&mut run, &mut lines);
            let (first, last) = (points[0], points[points.len() - 1]);
            let mean =
                |c: fn(&(f64, f64)) -> f64| px(points.iter().map(c).sum::<f64>() / points.len() as f64);
            let length: f64 = points.windows(2).map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1)).sum();
            lines.push(format!(
                "series: {} of {} points, {}, mean ({}, {}), length {}, from ({}, {}) to ({}, {}): {style}",
                e.tag,
                points.len(),
                extent(&points),
                mean(|p| p.0),
                mean(|p| p.1),
                px(length),
                px(first.0),
                px(first.1),
                px(last.0),
                px(last.1)
            ));
            continue;
        }
        let each = drawn.then_some(points.len());
        match &mut run {
            Some((tag, k, st, n, p)) if *tag == e.tag && *k == each && *st == style => {
                *n += 1;
                p.extend(points);
            }
            _ => {
                flush(&mut run, &mut lines);
                run = Some((e.tag.clone(), each, style, 1, points));
            }
        }
    }
    flush(&mut run, &mut lines);
    lines
}

/// One element of an SVG: its tag, its attributes and, for a `<text>`, what it says.
struct Element {
    tag: String,
    attrs: Vec<(String, String)>,
    text: String,
}

impl Element {
    fn get(&self, name: &str) -> Option<&str> {
        self.attrs.iter().find(|(k, _)| k == name).map(|(_, v)| v.as_str())
    }

    fn number(&self, name: &str) -> Option<f64> {
        self.get(name).and_then(|v| v.trim().parse().ok())
    }

    /// The points that place the element, in the viewBox's units: a polyline's or polygon's
    /// points, a path's numbers taken pairwise, a line's ends, a rectangle's or circle's corners.
    fn points(&self) -> Vec<(f64, f64)> {
        let pairs = |v: Vec<f64>| v.chunks_exact(2).map(|c| (c[0], c[1])).collect();
        let n = |k: &str| self.number(k).unwrap_or(0.0);
        match self.tag.as_str() {
            "polyline" | "polygon" => pairs(self.get("points").map(numbers).unwrap_or_default()),
            "path" => pairs(self.get("d").map(numbers).unwrap_or_default()),
            "line" => vec![(n("x1"), n("y1")), (n("x2"), n("y2"))],
            "rect" | "image" => vec![(n("x"), n("y")), (n("x") + n("width"), n("y") + n("height"))],
            "circle" => vec![(n("cx") - n("r"), n("cy") - n("r")), (n("cx") + n("r"), n("cy") + n("r"))],
            _ => Vec::new(),
        }
    }
}

/// The numbers of an attribute's value, whatever separates them.
fn numbers(value: &str) -> Vec<f64> {
    value
        .split(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e' | 'E')))
        .filter(|s| !s.is_empty())
        .filter_map(|s| s.parse().ok())
        .collect()
}

/// The elements of an SVG document in order (a reader for what plotters writes: no CDATA, no
/// elements inside a `<text>`).
fn parse(svg: &str) -> Vec<Element> {
    let unescape = |s: &str| {
        s.replace("&lt;", "<")
            .replace("&gt;", ">")
            .replace("&quot;", "\"")
            .replace("&apos;", "'")
            .replace("&amp;", "&")
    };
    let mut elements = Vec::new();
    let mut rest = svg;
    while let Some(at) = rest.find('<') {
        rest = &rest[at + 1..];
        if rest.starts_with(['/', '!', '?']) {
            rest = rest.find('>').map_or("", |end| &rest[end + 1..]);
            continue;
        }
        let name_end = rest.find(|c: char| c.is_whitespace() || c == '>' || c == '/').unwrap_or(rest.len());
        let tag = rest[..name_end].to_string();
        rest = &rest[name_end..];
        let mut attrs = Vec::new();
        let closed = loop {
            rest = rest.trim_start();
            if let Some(r) = rest.strip_prefix("/>") {
                rest = r;
                break true;
            }
            if let Some(r) = rest.strip_prefix('>') {
                rest = r;
                break false;
            }
            let Some(eq) = rest.find('=') else { panic!("<{tag}: an attribute without a value") };
            let name = rest[..eq].trim().to_string();
            let quote = rest[eq + 1..].chars().next().expect("a quoted value");
            let value_at = eq + 2;
            let end = value_at + rest[value_at..].find(quote).expect("the closing quote");
            attrs.push((name, unescape(&rest[value_at..end])));
            rest = &rest[end + 1..];
        };
        let mut text = String::new();
        if tag == "text" && !closed {
            let end = rest.find("</text>").expect("</text>");
            text = unescape(rest[..end].trim());
            rest = &rest[end + "</text>".len()..];
        }
        elements.push(Element { tag, attrs, text });
    }
    elements
}

/// How `now` differs from the golden file at `path`, line by line (`None` where it does not): each
/// line taken out or put in, with its line number in the golden file and the block it is in (the
/// last line above it that starts with `== `), the first 40 of them.
pub fn differences(path: &Path, now: &str) -> Option<String> {
    let then = match std::fs::read_to_string(path) {
        Ok(then) if then == now => return None,
        Ok(then) => then,
        Err(e) => return Some(format!("cannot read {}: {e} (PARAKIN_BLESS=1 writes it)", path.display())),
    };
    let (a, b): (Vec<&str>, Vec<&str>) = (then.lines().collect(), now.lines().collect());
    // the longest common subsequence, from the ends
    let mut common = vec![vec![0u32; b.len() + 1]; a.len() + 1];
    for i in (0..a.len()).rev() {
        for j in (0..b.len()).rev() {
            common[i][j] =
                if a[i] == b[j] { common[i + 1][j + 1] + 1 } else { common[i + 1][j].max(common[i][j + 1]) };
        }
    }
    let block = |i: usize| {
        a[..i.min(a.len())]
            .iter()
            .rev()
            .find_map(|l| l.strip_prefix("== "))
            .map_or(String::new(), |b| format!("{b}: "))
    };
    let (mut i, mut j, mut changes) = (0, 0, Vec::new());
    while i < a.len() || j < b.len() {
        if i < a.len() && j < b.len() && a[i] == b[j] {
            (i, j) = (i + 1, j + 1);
        } else if i < a.len() && (j == b.len() || common[i + 1][j] >= common[i][j + 1]) {
            changes.push(format!("  {}line {}: - {}", block(i + 1), i + 1, a[i]));
            i += 1;
        } else {
            changes.push(format!("  {}after line {}: + {}", block(i), i, b[j]));
            j += 1;
        }
    }
    let more = changes.len().saturating_sub(40);
    changes.truncate(40);
    if more > 0 {
        changes.push(format!("  and {more} more"));
    }
    Some(format!(
        "{} differs ('-' the golden line, '+' the line now; PARAKIN_BLESS=1 to accept deliberately, \
         and say why in the commit):\n{}",
        path.display(),
        changes.join("\n")
    ))
}
