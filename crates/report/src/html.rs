//! The report documents: one self-contained HTML file (inline SVG figures,
//! inline CSS, no scripts, no external resources) and a Markdown file with
//! PNG figures.

use crate::contents::Report;
use crate::figures::render_svg_with;

const CSS: &str = "
body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;max-width:1180px;margin:2rem auto;padding:0 1rem;color:#1b1b1b;line-height:1.5}
h1{font-size:1.9rem;margin-bottom:.2rem}h2{margin-top:2.4rem;border-bottom:1px solid #ddd;padding-bottom:.2rem}
.lede{color:#444;font-size:1.05rem}
div.scroll{overflow-x:auto}
table.cmp{border-collapse:collapse;margin:1rem 0;font-variant-numeric:tabular-nums;font-size:.86rem}
table.cmp caption{text-align:left;font-weight:600;margin-bottom:.4rem}
table.cmp th,table.cmp td{border:1px solid #d6d6d6;padding:.25rem .45rem;text-align:right}
table.cmp thead th{background:#f3f4f6;text-align:center}
table.cmp tbody th{text-align:left;background:#fafafa;font-weight:500}
td.paper{color:#555}td.ours{font-weight:600;color:#0b4f8a}
td.na{color:#b03a2e}table.cmp td.text{text-align:left;font-weight:400;min-width:9rem}
table.plain td.ours{white-space:nowrap}table.cmp td.verdict{text-align:center;font-weight:700}td.holds{color:#1e7b34;background:#eaf6ec}td.fails{color:#b03a2e;background:#fbecea}td.depends{color:#8a6d00;background:#fff8e1}td.no-difference{color:#355c7d;background:#eef3f8}td.untestable{color:#555;background:#f1f1f1}
div.ledger table.cmp{font-size:.78rem}div.ledger td,div.ledger th{overflow-wrap:anywhere}div.ledger td.text{min-width:5rem}div.ledger td.ours{white-space:normal}
td .why{display:block;font-weight:400;font-size:.75rem;color:#777}
tr.ratio th,tr.ratio td{background:#fffbea;font-style:italic}
figure{margin:1.6rem 0}figure svg{max-width:100%;height:auto;border:1px solid #eee}
figcaption{color:#555;font-size:.9rem}
code,pre{font-family:ui-monospace,Menlo,Consolas,monospace;font-size:.88rem}
pre{background:#f6f8fa;padding:.7rem;overflow-x:auto;white-space:pre-wrap;overflow-wrap:anywhere}
.note{background:#f6f8fa;border-left:3px solid #0b4f8a;padding:.5rem .8rem}
";

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// Escapes prose and turns `code` spans into <code>.
fn prose(s: &str) -> String {
    esc(s)
        .split('`')
        .enumerate()
        .map(|(i, part)| if i % 2 == 1 { format!("<code>{part}</code>") } else { part.to_string() })
        .collect()
}

/// Removes the XML prolog so the SVG can sit inside HTML.
fn inline_svg(svg: &str) -> &str {
    match svg.find("<svg") {
        Some(i) => &svg[i..],
        None => svg,
    }
}

/// A figure inline as SVG, with its caption.
fn figure_html(f: &crate::figures::Figure, axes: &[crate::figures::Axes]) -> Result<String, String> {
    let svg = render_svg_with(f, axes)?;
    Ok(format!(
        "<figure id=\"{}\">\n{}\n<figcaption>{} (<code>figures/{}.svg</code>)</figcaption></figure>\n",
        esc(&f.name),
        inline_svg(&svg),
        esc(&f.title),
        esc(&f.name)
    ))
}

/// The HTML report.
pub fn to_html(r: &Report) -> Result<String, String> {
    let p = &r.provenance;
    let mut h = String::with_capacity(1 << 20);
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n");
    h.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n");
    h.push_str("<title>neuroctl — the papers reproduced</title>\n<style>");
    h.push_str(CSS);
    h.push_str("</style></head><body>\n<h1>neuroctl — the papers reproduced</h1>\n");
    h.push_str(
        "<p class=\"lede\">Paper A: robust recurrent-neural-network sliding-mode control of a CNC X-Y table. \
         Paper B: RBF-neural-network self-tuning PID for a magnetic-levitation ball. Every number and figure below \
         was produced by simulation from the scenario files; the papers' numbers stand beside ours, cell by cell.</p>\n",
    );
    if p.quick {
        h.push_str("<p class=\"note\">This is a <strong>--quick</strong> run with shortened scenarios: the numbers are for smoke tests, not for comparison.</p>\n");
    }
    if let Some(l) = &r.ledger {
        h.push_str("<h2>The claims ledger</h2>\n<div class=\"scroll ledger\">");
        h.push_str(&l.table.to_html());
        h.push_str("</div>\n");
        h.push_str(&format!("<p>{}</p>\n", prose(&l.paragraph)));
        for (t, p) in &l.extra {
            h.push_str("<div class=\"scroll ledger\">");
            h.push_str(&t.to_html());
            h.push_str("</div>\n");
            h.push_str(&format!("<p>{}</p>\n", prose(p)));
        }
        h.push_str("<details><summary>One figure per claim and per calibration</summary>\n");
        for f in &l.figures {
            h.push_str(&figure_html(f, r.axes_of(&f.name))?);
        }
        h.push_str("</details>\n");
    }
    h.push_str("<h2>Tables</h2>\n");
    for s in &r.sections {
        h.push_str("<div class=\"scroll\">");
        h.push_str(&s.table.to_html());
        h.push_str("</div>\n");
        h.push_str(&format!("<p>{}</p>\n", prose(&s.paragraph)));
    }
    if !r.studies.is_empty() {
        h.push_str("<h2>Studies (ours)</h2>\n");
        for s in &r.studies {
            h.push_str("<div class=\"scroll\">");
            h.push_str(&s.table.to_html());
            h.push_str("</div>\n");
            h.push_str(&format!("<p>{}</p>\n", prose(&s.paragraph)));
        }
    }
    h.push_str("<h2>Figures</h2>\n");
    for f in &r.figures {
        h.push_str(&figure_html(f, r.axes_of(&f.name))?);
    }
    h.push_str("<h2>Provenance</h2>\n<pre>");
    h.push_str(&esc(&p.lines().join("\n")));
    h.push_str("</pre>\n</body></html>\n");
    Ok(h)
}

/// The Markdown report (figures as `figures/NAME.png`).
pub fn to_markdown(r: &Report) -> String {
    let p = &r.provenance;
    let mut m = String::from("# neuroctl — the papers reproduced\n\n");
    m.push_str("Paper A: robust RNN sliding-mode control of a CNC X-Y table. Paper B: RBF-NN self-tuning PID for a maglev ball. Every number below comes from simulation; the papers' numbers stand beside ours.\n\n");
    if p.quick {
        m.push_str("> This is a `--quick` run with shortened scenarios: smoke-test numbers only.\n\n");
    }
    if let Some(l) = &r.ledger {
        m.push_str("## The claims ledger\n\n");
        m.push_str(&l.table.to_markdown());
        m.push_str(&format!("\n{}\n\n", l.paragraph));
        for (t, p) in &l.extra {
            m.push_str(&t.to_markdown());
            m.push_str(&format!("\n{p}\n\n"));
        }
        for f in &l.figures {
            m.push_str(&format!("![{}](figures/{}.png)\n", f.title, f.name));
        }
        m.push('\n');
    }
    m.push_str("## Tables\n\n");
    for s in &r.sections {
        m.push_str(&s.table.to_markdown());
        m.push_str(&format!("\n{}\n\n", s.paragraph));
    }
    if !r.studies.is_empty() {
        m.push_str("## Studies (ours)\n\n");
        for s in &r.studies {
            m.push_str(&s.table.to_markdown());
            m.push_str(&format!("\n{}\n\n", s.paragraph));
        }
    }
    m.push_str("## Figures\n\n");
    for f in &r.figures {
        m.push_str(&format!("### {}\n\n![{}](figures/{}.png)\n\n", f.title, f.title, f.name));
    }
    m.push_str(&format!("## Provenance\n\n```\n{}\n```\n", p.lines().join("\n")));
    m
}
