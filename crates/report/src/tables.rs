//! The papers' tables beside ours, cell by cell, with the ratio between two
//! controllers; rendered as HTML and Markdown. A missing value (a failed
//! level, a fault, a cell the paper has no number for) prints as the paper's
//! "N/A".

/// One cell: the paper's value and ours.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Cell {
    /// The paper's number, if it has one.
    pub paper: Option<f64>,
    /// Our number, if the run produced one.
    pub ours: Option<f64>,
    /// Why ours is missing (e.g. "stuck to the magnet"), shown as a tooltip
    /// in HTML and a footnote-like suffix in Markdown.
    pub note: Option<String>,
    /// More about ours (e.g. "held 17/20; 0.0012–0.0031"), shown under the
    /// value in HTML and after it in Markdown.
    pub detail: Option<String>,
}

/// One controller's row.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// The label, e.g. "RRNN sliding mode / `rrnn-smc`".
    pub label: String,
    /// One cell per column.
    pub cells: Vec<Cell>,
}

/// A table of the paper's and our numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// The caption, e.g. "Table 2 — positioning, ss max squared error (mm²)".
    pub caption: String,
    /// Column headers.
    pub columns: Vec<String>,
    /// Rows.
    pub rows: Vec<Row>,
    /// `(label, numerator row, denominator row)`: a ratio row, paper and ours.
    pub ratio: Option<(String, usize, usize)>,
}

/// The paper's "N/A".
pub const NA: &str = "N/A";

/// Three significant digits, plain notation; `N/A` for `None` or non-finite.
pub fn fmt_sig3(v: Option<f64>) -> String {
    match v {
        Some(x) if x.is_finite() => {
            if x == 0.0 {
                return "0".into();
            }
            let mag = x.abs().log10().floor() as i32;
            let decimals = (2 - mag).max(0) as usize;
            format!("{x:.decimals$}")
        }
        _ => NA.into(),
    }
}

/// `a / b` when both exist and b ≠ 0.
pub fn ratio(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(a), Some(b)) if b != 0.0 && a.is_finite() && b.is_finite() => Some(a / b),
        _ => None,
    }
}

fn fmt_ratio(v: Option<f64>) -> String {
    match v {
        Some(x) => format!("{x:.2}×"),
        None => NA.into(),
    }
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

impl Table {
    /// The ratio cells `(paper, ours)` per column, if the table has a ratio.
    pub fn ratio_cells(&self) -> Option<Vec<(Option<f64>, Option<f64>)>> {
        let (_, n, d) = self.ratio.as_ref()?;
        let (num, den) = (self.rows.get(*n)?, self.rows.get(*d)?);
        Some(num.cells.iter().zip(&den.cells).map(|(a, b)| (ratio(a.paper, b.paper), ratio(a.ours, b.ours))).collect())
    }

    /// The table as HTML: two sub-columns per column (paper, ours).
    pub fn to_html(&self) -> String {
        let mut h = String::new();
        h.push_str("<table class=\"cmp\">\n<caption>");
        h.push_str(&esc(&self.caption));
        h.push_str("</caption>\n<thead><tr><th rowspan=\"2\">controller</th>");
        for c in &self.columns {
            h.push_str(&format!("<th colspan=\"2\">{}</th>", esc(c)));
        }
        h.push_str("</tr>\n<tr>");
        for _ in &self.columns {
            h.push_str("<th class=\"paper\">paper</th><th class=\"ours\">ours</th>");
        }
        h.push_str("</tr></thead>\n<tbody>\n");
        for r in &self.rows {
            h.push_str(&format!("<tr><th>{}</th>", esc(&r.label)));
            for c in &r.cells {
                h.push_str(&format!("<td class=\"paper\">{}</td>", fmt_sig3_paper(c.paper)));
                let detail =
                    c.detail.as_ref().map(|d| format!("<span class=\"why\">{}</span>", esc(d))).unwrap_or_default();
                match (&c.ours, &c.note) {
                    (None, Some(n)) => h.push_str(&format!(
                        "<td class=\"ours na\" title=\"{}\">{NA}<span class=\"why\">{}</span>{detail}</td>",
                        esc(n),
                        esc(n)
                    )),
                    _ => h.push_str(&format!("<td class=\"ours\">{}{detail}</td>", fmt_sig3(c.ours))),
                }
            }
            h.push_str("</tr>\n");
        }
        if let (Some((label, _, _)), Some(cells)) = (&self.ratio, self.ratio_cells()) {
            h.push_str(&format!("<tr class=\"ratio\"><th>{}</th>", esc(label)));
            for (p, o) in cells {
                h.push_str(&format!(
                    "<td class=\"paper\">{}</td><td class=\"ours\">{}</td>",
                    fmt_ratio(p),
                    fmt_ratio(o)
                ));
            }
            h.push_str("</tr>\n");
        }
        h.push_str("</tbody></table>\n");
        h
    }

    /// The table as GitHub-flavoured Markdown, "paper / ours" per cell.
    pub fn to_markdown(&self) -> String {
        let mut m = format!("**{}** (each cell: paper / ours)\n\n| controller |", self.caption);
        for c in &self.columns {
            m.push_str(&format!(" {c} |"));
        }
        m.push_str("\n|---|");
        for _ in &self.columns {
            m.push_str("---|");
        }
        m.push('\n');
        for r in &self.rows {
            m.push_str(&format!("| {} |", r.label));
            for c in &r.cells {
                let mut ours = match (&c.ours, &c.note) {
                    (None, Some(n)) => format!("{NA} ({n})"),
                    _ => fmt_sig3(c.ours),
                };
                if let Some(d) = &c.detail {
                    ours.push_str(&format!(" ({d})"));
                }
                m.push_str(&format!(" {} / {} |", fmt_sig3_paper(c.paper), ours));
            }
            m.push('\n');
        }
        if let (Some((label, _, _)), Some(cells)) = (&self.ratio, self.ratio_cells()) {
            m.push_str(&format!("| *{label}* |"));
            for (p, o) in cells {
                m.push_str(&format!(" {} / {} |", fmt_ratio(p), fmt_ratio(o)));
            }
            m.push('\n');
        }
        m
    }
}

/// A plain table of our numbers (no paper column), e.g. the robustness
/// studies.
#[derive(Debug, Clone, PartialEq)]
pub struct PlainTable {
    /// The caption.
    pub caption: String,
    /// Column headers (the first is the row label's).
    pub columns: Vec<String>,
    /// Rows of formatted cells (the first is the label).
    pub rows: Vec<Vec<String>>,
}

impl PlainTable {
    /// As HTML.
    pub fn to_html(&self) -> String {
        let mut h = format!("<table class=\"cmp plain\">\n<caption>{}</caption>\n<thead><tr>", esc(&self.caption));
        for c in &self.columns {
            h.push_str(&format!("<th>{}</th>", esc(c)));
        }
        h.push_str("</tr></thead>\n<tbody>\n");
        for r in &self.rows {
            h.push_str("<tr>");
            for (i, c) in r.iter().enumerate() {
                if i == 0 {
                    h.push_str(&format!("<th>{}</th>", esc(c)));
                } else {
                    h.push_str(&format!("<td class=\"{}\">{}</td>", plain_cell_class(c), esc(c)));
                }
            }
            h.push_str("</tr>\n");
        }
        h.push_str("</tbody></table>\n");
        h
    }

    /// As Markdown.
    pub fn to_markdown(&self) -> String {
        let mut m = format!("**{}**\n\n|", self.caption);
        for c in &self.columns {
            m.push_str(&format!(" {c} |"));
        }
        m.push_str("\n|");
        for _ in &self.columns {
            m.push_str("---|");
        }
        m.push('\n');
        for r in &self.rows {
            m.push('|');
            for c in r {
                m.push_str(&format!(" {c} |"));
            }
            m.push('\n');
        }
        m
    }
}

/// The paper's numbers are printed as the paper prints them (up to 4
/// decimals), not re-rounded.
fn fmt_sig3_paper(v: Option<f64>) -> String {
    match v {
        Some(x) if x.is_finite() => {
            let s = format!("{x:.4}");
            let s = s.trim_end_matches('0').trim_end_matches('.');
            s.to_string()
        }
        _ => NA.into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table() -> Table {
        Table {
            caption: "Table 3".into(),
            columns: vec!["1 Hz".into(), "10 Hz".into()],
            rows: vec![
                Row {
                    label: "RBF".into(),
                    cells: vec![
                        Cell { paper: Some(0.0011), ours: Some(0.000472), note: None, detail: None },
                        Cell { paper: Some(0.0013), ours: None, note: Some("ball fell".into()), detail: None },
                    ],
                },
                Row {
                    label: "PID".into(),
                    cells: vec![
                        Cell { paper: Some(0.0022), ours: Some(0.000944), note: None, detail: None },
                        Cell { paper: Some(0.0041), ours: Some(0.00065), note: None, detail: None },
                    ],
                },
            ],
            ratio: Some(("PID / RBF".into(), 1, 0)),
        }
    }

    #[test]
    fn values_format_to_three_significant_digits_and_missing_ones_as_na() {
        assert_eq!(fmt_sig3(Some(11.923)), "11.9");
        assert_eq!(fmt_sig3(Some(0.000472)), "0.000472");
        assert_eq!(fmt_sig3(Some(1234.5)), "1234");
        assert_eq!(fmt_sig3(Some(0.0)), "0");
        assert_eq!(fmt_sig3(None), "N/A");
        assert_eq!(fmt_sig3(Some(f64::NAN)), "N/A");
        assert_eq!(fmt_sig3_paper(Some(0.0014)), "0.0014");
        assert_eq!(fmt_sig3_paper(Some(20.4)), "20.4");
    }

    #[test]
    fn ratio_is_computed_per_column_and_missing_when_a_side_is_missing() {
        let t = table();
        let r = t.ratio_cells().unwrap();
        assert!((r[0].0.unwrap() - 2.0).abs() < 1e-12);
        assert!((r[0].1.unwrap() - 2.0).abs() < 1e-12);
        assert!((r[1].0.unwrap() - 0.0041 / 0.0013).abs() < 1e-12);
        assert_eq!(r[1].1, None);
        assert_eq!(ratio(Some(1.0), Some(0.0)), None);
    }

    #[test]
    fn html_and_markdown_show_paper_and_ours_cell_by_cell() {
        let t = table();
        let h = t.to_html();
        assert!(h.contains("<td class=\"paper\">0.0011</td><td class=\"ours\">0.000472</td>"));
        assert!(h.contains("N/A<span class=\"why\">ball fell</span>"));
        assert!(h.contains("<td class=\"paper\">2.00×</td><td class=\"ours\">2.00×</td>"));
        let m = t.to_markdown();
        assert!(m.contains("| RBF | 0.0011 / 0.000472 | 0.0013 / N/A (ball fell) |"), "{m}");
        assert!(m.contains("| *PID / RBF* | 2.00× / 2.00× | 3.15× / N/A |"), "{m}");
    }

    #[test]
    fn plain_tables_render_every_cell() {
        let t = PlainTable {
            caption: "R".into(),
            columns: vec!["controller".into(), "median".into()],
            rows: vec![vec!["pid".into(), "0.5".into()]],
        };
        assert!(t.to_html().contains("<th>pid</th><td class=\"ours\">0.5</td>"));
        assert!(t.to_markdown().contains("| pid | 0.5 |"));
    }

    #[test]
    fn a_cells_detail_follows_its_value_in_both_formats() {
        let mut t = table();
        t.rows[0].cells[0].detail = Some("held 17/20, 0.001–0.002".into());
        t.rows[0].cells[1].detail = Some("held 0/20; lost: magnet 20".into());
        let m = t.to_markdown();
        assert!(m.contains("0.0011 / 0.000472 (held 17/20, 0.001–0.002) |"), "{m}");
        assert!(m.contains("N/A (ball fell) (held 0/20; lost: magnet 20) |"), "{m}");
        let h = t.to_html();
        assert!(h.contains("0.000472<span class=\"why\">held 17/20, 0.001–0.002</span>"), "{h}");
    }

    #[test]
    fn html_escapes_labels() {
        let mut t = table();
        t.rows[0].label = "a<b>&".into();
        assert!(t.to_html().contains("a&lt;b&gt;&amp;"));
    }
}

/// The HTML class of a plain table's cell: a verdict gets its colour, a
/// number (or a short numeric phrase such as "0.00159 (held 20/20)") is set
/// right-aligned like the comparison tables' values, prose left-aligned.
fn plain_cell_class(c: &str) -> &'static str {
    // A verdict, alone or first in "verdict · effect".
    match c.split(" · ").next().unwrap_or(c) {
        "holds" => "verdict holds",
        "fails" => "verdict fails",
        "depends" => "verdict depends",
        "no-difference" => "verdict no-difference",
        "untestable" => "verdict untestable",
        _ => {
            let numeric = c.chars().next().is_some_and(|ch| ch.is_ascii_digit() || "+-−∞[—<>".contains(ch))
                || c.starts_with("N/A");
            if numeric && c.chars().count() <= 48 {
                "ours"
            } else {
                "text"
            }
        }
    }
}

#[cfg(test)]
mod plain_cell_tests {
    use super::plain_cell_class;

    #[test]
    fn verdicts_numbers_and_prose_get_their_classes() {
        assert_eq!(plain_cell_class("holds"), "verdict holds");
        assert_eq!(plain_cell_class("fails"), "verdict fails");
        assert_eq!(plain_cell_class("depends"), "verdict depends");
        assert_eq!(plain_cell_class("no-difference · none"), "verdict no-difference");
        assert_eq!(plain_cell_class("untestable · none"), "verdict untestable");
        assert_eq!(plain_cell_class("holds · consistent"), "verdict holds");
        assert_eq!(plain_cell_class("1.00 [0.384, 1.06] (n = 64)"), "ours");
        assert_eq!(plain_cell_class("N/A (N/A–N/A), held 0/20"), "ours");
        assert_eq!(plain_cell_class("The RRNN has a smaller mean contour error than the RNN."), "text");
        assert_eq!(plain_cell_class("controller.per_sample_rates (PRCC -0.65): fails for true"), "text");
    }
}
