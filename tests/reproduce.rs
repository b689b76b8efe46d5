//! `neuroctl reproduce --quick` writes every file of the report, and they
//! are what they claim to be: every number of Tables 1–3 and of the claims
//! ledger in report.md and report.html is the one in results.json,
//! tables/*.json and claims/claims.json, through the report's own
//! formatting functions.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::OnceLock;

use neuroctl_report::claims::fmt_stat;
use neuroctl_report::tables::fmt_sig3;
use serde_json::Value;

const FIGURE_SIZE: (u32, u32) = (960, 720);

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("neuroctl-repro-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The tests that read the shared `reproduce --quick` run; the last to
/// finish (without a panic) removes its directory.
const SHARED_RUN_USERS: usize = 3;
static SHARED_RUN_LEFT: AtomicUsize = AtomicUsize::new(SHARED_RUN_USERS);

/// One `reproduce --quick` of both papers for the whole test binary (it takes
/// minutes in a debug build): its directory and stdout.
fn quick_all() -> &'static (PathBuf, String) {
    static RUN: OnceLock<(PathBuf, String)> = OnceLock::new();
    RUN.get_or_init(|| {
        let out = out_dir("all");
        let o = Command::new(env!("CARGO_BIN_EXE_neuroctl"))
            .args(["reproduce", "--quick", "--jobs", "2", "--out", out.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        (out, String::from_utf8_lossy(&o.stdout).into_owned())
    })
}

/// Marks a user of the shared run done (kept on a panic, for a look).
struct SharedRunUser;
impl Drop for SharedRunUser {
    fn drop(&mut self) {
        if !std::thread::panicking() && SHARED_RUN_LEFT.fetch_sub(1, Ordering::SeqCst) == 1 {
            let _ = std::fs::remove_dir_all(&quick_all().0);
        }
    }
}

#[test]
fn quick_reproduce_writes_results_traces_figures_and_a_self_contained_report() {
    let _user = SharedRunUser;
    let (out, stdout) = quick_all();
    assert!(stdout.contains("wall time"), "{stdout}");

    // results.json covers every experiment × controller pair.
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    let exps = r["experiments"].as_array().unwrap();
    let mut pairs: Vec<(String, String)> = exps
        .iter()
        .map(|e| (e["scenario"].as_str().unwrap().to_string(), e["controller"].as_str().unwrap().to_string()))
        .collect();
    pairs.sort();
    // Every experiment each system declares (the papers' runs, the long
    // runs and their robust twins), with its controllers.
    let mut expected = Vec::new();
    for sys in neuroctl_systems::REGISTRY.systems() {
        for (s, controllers) in sys.experiments {
            for c in *controllers {
                expected.push((s.to_string(), c.to_string()));
            }
        }
    }
    // The paper's RNN with its own rates, as named variants.
    expected.push(("xy-circle-rnn-rates".into(), "rnn".into()));
    expected.push(("xy-window-rnn-rates".into(), "rnn".into()));
    // The input-scale sensitivity variants.
    for contour in ["xy-circle", "xy-window"] {
        for scale in ["e", "edot"] {
            for factor in neuroctl_systems::batch::INPUT_SCALE_FACTORS {
                for c in neuroctl_systems::batch::INPUT_SCALE_CONTROLLERS {
                    expected.push((neuroctl_systems::batch::input_scale_variant(contour, scale, factor), c.into()));
                }
            }
        }
    }
    expected.sort();
    assert_eq!(pairs, expected);

    // Provenance: the command, the version with its commit, every seed, the threads.
    let p = &r["provenance"];
    assert!(p["command"].as_str().unwrap().contains("reproduce --quick"), "{p}");
    let version = p["version"].as_str().unwrap();
    assert!(version.starts_with(env!("CARGO_PKG_VERSION")) && version.contains('('), "{version}");
    let seeds: Vec<&str> = p["seeds"].as_array().unwrap().iter().map(|s| s.as_str().unwrap()).collect();
    assert!(seeds.iter().any(|s| s.starts_with("sim.seed = ")), "{seeds:?}");
    assert!(seeds.iter().any(|s| s.contains(&format!("seed {}", neuroctl_ledger::DEFAULT_SEED))), "{seeds:?}");
    assert!(seeds.iter().any(|s| s.starts_with("paper B study: sim.seed = 1..=")), "{seeds:?}");
    assert_eq!(p["threads"], 2);
    assert!(p["wall_s"].as_f64().unwrap() > 0.0);
    for e in exps {
        let keys: Vec<&String> = e.as_object().unwrap().keys().collect();
        assert_eq!(keys.len(), 6, "{e}");
        // A trace per experiment.
        let trace = out.join("traces").join(format!(
            "{}--{}.csv",
            e["scenario"].as_str().unwrap(),
            e["controller"].as_str().unwrap()
        ));
        assert!(trace.exists(), "{}", trace.display());
    }

    // The HTML is self-contained: no external scripts, styles, fonts or images.
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    for bad in ["<script", "src=\"http", "href=\"http", "@import", "url(", "<link", "<img"] {
        assert!(!html.contains(bad), "report.html contains {bad}");
    }
    for needle in ["Table 1", "Table 2", "Table 3", "<svg", "Provenance", "--quick"] {
        assert!(html.contains(needle), "report.html lacks {needle}");
    }
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("Table 2") && md.contains("figures/b-fig10-position.png"));
    // The claims ledger comes first, and its claims.json is written.
    for (doc, heading) in [(&html, "<h2>Tables</h2>"), (&md, "## Tables")] {
        let (ledger, tables) = (doc.find("The claims ledger").unwrap(), doc.find(heading).unwrap());
        assert!(ledger < tables, "the ledger is not at the top");
    }
    let claims: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("claims/claims.json")).unwrap()).unwrap();
    assert!(claims["claims"].as_array().unwrap().len() >= 12);
    assert!(md.contains("figures/claim-A1.png") && html.contains("id=\"claim-B2\""));

    // Every figure exists as SVG and as a PNG that decodes at the expected size.
    let figs = out.join("figures");
    let mut pngs = 0;
    for entry in std::fs::read_dir(&figs).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        assert!(!name.starts_with('.'), "temporary file left: {name}");
        if path.extension().is_some_and(|e| e == "png") {
            let decoder = png::Decoder::new(std::fs::File::open(&path).unwrap());
            let mut reader = decoder.read_info().unwrap();
            let mut buf = vec![0; reader.output_buffer_size()];
            let info = reader.next_frame(&mut buf).unwrap();
            assert_eq!((info.width, info.height), FIGURE_SIZE, "{name}");
            assert!(path.with_extension("svg").exists(), "{name} has no SVG twin");
            assert!(md.contains(&format!("figures/{name}")), "report.md does not show {name}");
            pngs += 1;
        }
    }
    for fig in [
        "a-fig4-circle-rnn",
        "a-fig5-window-rrnn-smc",
        "b-fig10-position",
        "b-fig13-gains-jacobian",
        "b-fig20-gains-jacobian",
    ] {
        assert!(figs.join(format!("{fig}.png")).exists(), "{fig}");
        assert!(html.contains(&format!("id=\"{fig}\"")), "{fig} not inline in the HTML");
    }
    assert!(pngs >= 18, "only {pngs} figures");

    // Paper B's tables over designs × seeds.
    for (name, key) in [("table2.json", "gap_mm"), ("table3.json", "freq_hz")] {
        let t: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("tables").join(name)).unwrap()).unwrap();
        let rows = t["rows"].as_array().unwrap();
        let designs: std::collections::BTreeSet<&str> = rows.iter().map(|r| r["design"].as_str().unwrap()).collect();
        assert!(designs.len() >= 4, "{designs:?}");
        for r in rows {
            for k in ["design", "controller", key, "seeds", "held_frac", "median", "p05", "p95"] {
                assert!(r.get(k).is_some(), "{name}: row lacks {k}: {r}");
            }
            assert_eq!(r["seeds"].as_u64().unwrap() as usize, t["seeds"].as_array().unwrap().len());
            // null exactly where no seed held.
            assert_eq!(r["median"].is_null(), r["held_frac"].as_f64().unwrap() == 0.0, "{r}");
        }
    }
    for name in ["mechanism.json", "noise.json"] {
        assert!(out.join("tables").join(name).exists(), "{name}");
    }
    for fig in ["b-jacobian-vs-true", "b-noise-sweep"] {
        assert!(figs.join(format!("{fig}.png")).exists(), "{fig}");
    }
    assert!(html.contains("over designs"), "report.html lacks the seed tables");
}

#[test]
fn reproduce_one_paper_only_and_reject_zero_jobs() {
    let out = out_dir("b");
    let o = Command::new(env!("CARGO_BIN_EXE_neuroctl"))
        .args(["reproduce", "--quick", "--paper", "b", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    let maglev = neuroctl_systems::REGISTRY.systems().iter().find(|s| s.paper == "b").unwrap();
    let expected: usize = maglev.experiments.iter().map(|(_, c)| c.len()).sum();
    assert_eq!(r["experiments"].as_array().unwrap().len(), expected);
    assert!(r["experiments"].as_array().unwrap().iter().all(|e| e["scenario"].as_str().unwrap().starts_with("maglev")));
    let o = Command::new(env!("CARGO_BIN_EXE_neuroctl"))
        .args(["reproduce", "--jobs", "0", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&out);
}

// ---------------------------------------------------------------------------
// The report's numbers against the JSON files (issue 21, item 5).

/// One cell of a paper-vs-ours table, as printed: the paper's text, ours,
/// and the parenthesized notes or details after ours.
#[derive(Debug, Clone, PartialEq)]
struct PrintedCell {
    paper: String,
    ours: String,
    extras: Vec<String>,
}

/// A table as printed: its caption, column headers and labelled rows.
#[derive(Debug, Clone, PartialEq)]
struct PrintedTable {
    caption: String,
    columns: Vec<String>,
    rows: Vec<(String, Vec<PrintedCell>)>,
}

impl PrintedTable {
    fn row(&self, label: &str) -> &[PrintedCell] {
        &self.rows.iter().find(|(l, _)| l == label).unwrap_or_else(|| panic!("{}: no row {label:?}", self.caption)).1
    }

    fn cell(&self, label: &str, column: &str) -> &PrintedCell {
        let i = self.columns.iter().position(|c| c == column).unwrap_or_else(|| panic!("no column {column:?}"));
        &self.row(label)[i]
    }
}

/// "0.0212 (held 1/3, 0.0212–0.0212; lost: limit-cycle 2)" → ours and its extras.
fn split_ours(text: &str) -> (String, Vec<String>) {
    match text.find(" (") {
        None => (text.to_string(), Vec::new()),
        Some(i) => {
            let rest = text[i + 2..].strip_suffix(')').unwrap_or_else(|| panic!("unbalanced: {text}"));
            (text[..i].to_string(), rest.split(") (").map(str::to_string).collect())
        }
    }
}

fn md_cells(line: &str) -> Vec<String> {
    let inner = line.trim().strip_prefix('|').and_then(|l| l.strip_suffix('|')).unwrap_or_else(|| panic!("{line}"));
    inner.split(" | ").map(|c| c.trim().to_string()).collect()
}

/// The Markdown table whose bold caption starts with `prefix`; `cmp`: a
/// paper-vs-ours table ("paper / ours" cells) rather than a plain one.
fn md_table(md: &str, prefix: &str, cmp: bool) -> PrintedTable {
    let start = md.find(&format!("**{prefix}")).unwrap_or_else(|| panic!("report.md has no table {prefix:?}"));
    let mut lines = md[start..].lines();
    let head = lines.next().unwrap();
    let caption = head[2..head[2..].find("**").unwrap() + 2].to_string();
    let lines: Vec<&str> = lines.skip_while(|l| l.trim().is_empty()).take_while(|l| l.starts_with('|')).collect();
    let columns = md_cells(lines[0])[1..].to_vec();
    assert!(lines[1].starts_with("|---|"), "{prefix}: {}", lines[1]);
    let rows = lines[2..]
        .iter()
        .map(|l| {
            let c = md_cells(l);
            let label = c[0].trim_matches('*').to_string();
            let cells = c[1..]
                .iter()
                .map(|t| {
                    if !cmp {
                        return PrintedCell { paper: String::new(), ours: t.clone(), extras: Vec::new() };
                    }
                    let (paper, ours) = t.split_once(" / ").unwrap_or_else(|| panic!("{prefix}: cell {t:?}"));
                    let (ours, extras) = split_ours(ours);
                    PrintedCell { paper: paper.to_string(), ours, extras }
                })
                .collect::<Vec<_>>();
            assert_eq!(cells.len(), columns.len(), "{prefix}: row {label}");
            (label, cells)
        })
        .collect();
    PrintedTable { caption, columns, rows }
}

fn unescape(s: &str) -> String {
    s.replace("&lt;", "<").replace("&gt;", ">").replace("&quot;", "\"").replace("&amp;", "&")
}

/// The `(tag, attributes, inner HTML)` of each `<th>`/`<td>` in `row`.
fn html_cells(row: &str) -> Vec<(String, String, String)> {
    let mut out = Vec::new();
    let mut rest = row;
    while let Some(i) = rest.find("<t") {
        let tag = &rest[i + 1..i + 3];
        if tag != "th" && tag != "td" {
            rest = &rest[i + 2..];
            continue;
        }
        let open_end = i + rest[i..].find('>').unwrap();
        let attrs = rest[i + 3..open_end].trim().to_string();
        let close = format!("</{tag}>");
        let end = open_end + rest[open_end..].find(&close).unwrap();
        out.push((tag.to_string(), attrs, rest[open_end + 1..end].to_string()));
        rest = &rest[end + close.len()..];
    }
    out
}

/// The text before the first `<span`, and each span's text.
fn html_text(inner: &str) -> (String, Vec<String>) {
    let mut parts = inner.split("<span class=\"why\">");
    let head = unescape(parts.next().unwrap());
    let spans = parts.map(|p| unescape(p.split("</span>").next().unwrap())).collect();
    (head, spans)
}

/// The HTML table whose caption starts with `prefix` (as [`md_table`]).
fn html_table(html: &str, prefix: &str, cmp: bool) -> PrintedTable {
    let start =
        html.find(&format!("<caption>{prefix}")).unwrap_or_else(|| panic!("report.html has no table {prefix:?}"));
    let body = &html[start..start + html[start..].find("</table>").unwrap()];
    let caption = unescape(&body["<caption>".len()..body.find("</caption>").unwrap()]);
    let (thead, tbody) = body.split_once("<tbody>").unwrap();
    let head_row = &thead[thead.find("<tr>").unwrap()..];
    let head_row = &head_row[..head_row.find("</tr>").unwrap()];
    let columns: Vec<String> = html_cells(head_row).into_iter().skip(1).map(|c| unescape(&c.2)).collect();
    let rows = tbody
        .split("</tr>")
        .filter(|r| r.contains("<tr"))
        .map(|r| {
            let c = html_cells(r);
            assert_eq!(c[0].0, "th", "{prefix}: {r}");
            let label = unescape(&c[0].2);
            let cells: Vec<PrintedCell> = if cmp {
                c[1..]
                    .chunks(2)
                    .map(|pair| {
                        assert!(pair[0].1.contains("paper") && pair[1].1.contains("ours"), "{prefix}: {r}");
                        let (ours, extras) = html_text(&pair[1].2);
                        PrintedCell { paper: unescape(&pair[0].2), ours, extras }
                    })
                    .collect()
            } else {
                c[1..]
                    .iter()
                    .map(|x| PrintedCell { paper: String::new(), ours: unescape(&x.2), extras: Vec::new() })
                    .collect()
            };
            assert_eq!(cells.len(), columns.len(), "{prefix}: row {label}");
            (label, cells)
        })
        .collect();
    PrintedTable { caption, columns, rows }
}

/// The same table from both documents, which must agree cell by cell.
fn both(md: &str, html: &str, prefix: &str, cmp: bool) -> PrintedTable {
    let (m, h) = (md_table(md, prefix, cmp), html_table(html, prefix, cmp));
    assert_eq!(m, h, "report.md and report.html differ in {prefix:?}");
    m
}

/// A number of the JSON files: a number, "inf"/"-inf", or null (None).
fn num(v: &Value) -> Option<f64> {
    match v {
        Value::Number(n) => n.as_f64(),
        Value::String(s) if s == "inf" => Some(f64::INFINITY),
        Value::String(s) if s == "-inf" => Some(f64::NEG_INFINITY),
        Value::Null => None,
        v => panic!("not a number: {v}"),
    }
}

/// The ratio row's "ours": `a / b` to two decimals, from the JSON values.
fn ratio_text(a: Option<f64>, b: Option<f64>) -> String {
    match (a, b) {
        (Some(a), Some(b)) if b != 0.0 => format!("{:.2}×", a / b),
        _ => "N/A".into(),
    }
}

/// The report's short words for a lost level, by the metric's failure key.
fn lost_words(failure: &str) -> &'static str {
    match failure {
        "magnet" => "stuck to the magnet",
        "floor" => "fell to the floor",
        "limit-cycle" => "limit cycle",
        "bound" => "error beyond the bound",
        "fault" => "run faulted",
        other => panic!("unknown failure {other}"),
    }
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The metrics object of one experiment in results.json.
fn metrics<'a>(results: &'a Value, scenario: &str, controller: &str) -> &'a Value {
    &results["experiments"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["scenario"] == scenario && e["controller"] == controller)
        .unwrap_or_else(|| panic!("results.json lacks {scenario} × {controller}"))["metrics"]
}

#[test]
fn every_cell_of_tables_1_to_3_is_the_number_in_results_json_in_both_documents() {
    let _user = SharedRunUser;
    let (out, _) = quick_all();
    let (md, html) = (
        std::fs::read_to_string(out.join("report.md")).unwrap(),
        std::fs::read_to_string(out.join("report.html")).unwrap(),
    );
    let results = read_json(&out.join("results.json"));
    let mut checked = 0usize;

    // Table 1: row → (scenario suffix, controller); column → (contour, metric);
    // the paper's numbers as paper A prints them.
    let t1 = both(&md, &html, "Table 1 (paper A)", true);
    assert_eq!(t1.columns, ["mean, circle", "mean, window", "std, circle", "std, window"]);
    let columns =
        [("xy-circle", "mean_um"), ("xy-window", "mean_um"), ("xy-circle", "std_um"), ("xy-window", "std_um")];
    let rnn_paper = ["20.4", "50.7", "21.1", "51.8"];
    let rows = [
        ("RNN / rnn, RRNN rates", "", "rnn", rnn_paper),
        ("rnn, the paper's RNN rates", "-rnn-rates", "rnn", rnn_paper),
        ("RRNN sliding mode / rrnn-smc", "", "rrnn-smc", ["7.5", "10.2", "4.6", "15.7"]),
        ("smc-pid (ablation: no network)", "", "smc-pid", ["N/A"; 4]),
    ];
    let t1_value =
        |suffix: &str, c: &str, (sc, key): (&str, &str)| num(&metrics(&results, &format!("{sc}{suffix}"), c)[key]);
    for (label, suffix, c, paper) in rows {
        for (i, col) in columns.iter().enumerate() {
            let cell = t1.cell(label, &t1.columns[i]);
            assert_eq!(cell.paper, paper[i], "Table 1 {label} / {}", t1.columns[i]);
            assert_eq!(cell.ours, fmt_sig3(t1_value(suffix, c, *col)), "Table 1 {label} / {}", t1.columns[i]);
            assert!(cell.extras.is_empty());
            checked += 1;
        }
    }
    // Its ratio row: the RNN with its own rates over the RRNN.
    for (i, col) in columns.iter().enumerate() {
        let cell = t1.cell("ratio RNN (own rates) / RRNN", &t1.columns[i]);
        let paper: [f64; 2] = [[20.4, 50.7, 21.1, 51.8][i], [7.5, 10.2, 4.6, 15.7][i]];
        assert_eq!(cell.paper, format!("{:.2}×", paper[0] / paper[1]));
        assert_eq!(cell.ours, ratio_text(t1_value("-rnn-rates", "rnn", *col), t1_value("", "rrnn-smc", *col)));
        checked += 1;
    }

    // Table 2, one draw: the levels' measured-gap metric; a lost level is
    // N/A with the reason for it.
    let t2 = both(&md, &html, "Table 2 (paper B) — one draw", true);
    let mm_columns: Vec<String> = (1..=7).map(|mm| format!("{mm} mm")).collect();
    assert_eq!(t2.columns, mm_columns);
    let t2_paper = [
        ("RBFNN-PID / rbf-pid", "rbf-pid", ["0.0014", "0.0053", "0.0026", "0.0016", "0.0021", "0.0012", "0.0028"]),
        ("PID / pid", "pid", ["N/A", "0.0161", "0.0041", "0.0017", "0.0019", "0.0018", "0.0029"]),
    ];
    let level = |c: &str, mm: usize| -> Value {
        metrics(&results, "maglev-positioning", c)["levels"]
            .as_array()
            .unwrap()
            .iter()
            .find(|l| l["gap_mm"].as_f64() == Some(mm as f64))
            .unwrap_or_else(|| panic!("no {mm} mm level"))
            .clone()
    };
    for (label, c, paper) in t2_paper {
        for mm in 1..=7 {
            let (cell, l) = (t2.cell(label, &mm_columns[mm - 1]), level(c, mm));
            assert_eq!(cell.paper, paper[mm - 1], "Table 2 {label} {mm} mm");
            assert_eq!(cell.ours, fmt_sig3(num(&l["ss_max_sq_err_mm2"])), "Table 2 {label} {mm} mm");
            match l["failure"].as_str() {
                Some(f) => assert_eq!(cell.extras, [lost_words(f)], "Table 2 {label} {mm} mm"),
                None => assert!(cell.extras.is_empty(), "Table 2 {label} {mm} mm: {cell:?}"),
            }
            checked += 1;
        }
    }
    for mm in 1..=7 {
        let cell = t2.cell("ratio PID / RBF-PID", &mm_columns[mm - 1]);
        let v = |c: &str| num(&level(c, mm)["ss_max_sq_err_mm2"]);
        assert_eq!(cell.ours, ratio_text(v("pid"), v("rbf-pid")), "Table 2 ratio {mm} mm");
        checked += 1;
    }

    // Table 3, one draw: the sines.
    let t3 = both(&md, &html, "Table 3 (paper B) — one draw", true);
    assert_eq!(t3.columns, ["1 Hz", "10 Hz"]);
    let sines = ["maglev-sine-1hz", "maglev-sine-10hz"];
    let t3_value = |sc: &str, c: &str| num(&metrics(&results, sc, c)["ss_max_sq_err_mm2"]);
    for (label, c, paper) in
        [("RBFNN-PID / rbf-pid", "rbf-pid", ["0.0011", "0.0013"]), ("PID / pid", "pid", ["0.0022", "0.0041"])]
    {
        for (i, sc) in sines.iter().enumerate() {
            let cell = t3.cell(label, &t3.columns[i]);
            assert_eq!(cell.paper, paper[i]);
            assert_eq!(cell.ours, fmt_sig3(t3_value(sc, c)), "Table 3 {label} {sc}");
            checked += 1;
        }
    }
    for (i, sc) in sines.iter().enumerate() {
        let cell = t3.cell("ratio PID / RBF-PID", &t3.columns[i]);
        assert_eq!(cell.ours, ratio_text(t3_value(sc, "pid"), t3_value(sc, "rbf-pid")));
        checked += 1;
    }

    // Tables 2 and 3 over designs × seeds: the medians, held counts, ranges
    // and losses of tables/table2.json and table3.json.
    for (prefix, file, key, columns) in [
        (
            "Table 2 (paper B) over designs",
            "table2.json",
            "gap_mm",
            (1..=7).map(|mm| (mm as f64, format!("{mm} mm"))).collect::<Vec<_>>(),
        ),
        (
            "Table 3 (paper B) over designs",
            "table3.json",
            "freq_hz",
            vec![(1.0, "1 Hz".into()), (10.0, "10 Hz".into())],
        ),
    ] {
        let t = both(&md, &html, prefix, true);
        let j = read_json(&out.join("tables").join(file));
        let designs: Vec<&str> =
            j["designs"].as_array().unwrap().iter().map(|d| d["design"].as_str().unwrap()).collect();
        assert!(designs.len() >= 4);
        let labels: Vec<String> =
            designs.iter().flat_map(|d| [format!("{d} / rbf-pid"), format!("{d} / pid")]).collect();
        assert_eq!(t.rows.iter().map(|r| r.0.clone()).collect::<Vec<_>>(), labels, "{prefix}: rows");
        assert_eq!(t.columns, columns.iter().map(|c| c.1.clone()).collect::<Vec<_>>());
        for r in j["rows"].as_array().unwrap() {
            let (d, c, at) =
                (r["design"].as_str().unwrap(), r["controller"].as_str().unwrap(), r[key].as_f64().unwrap());
            let col = &columns.iter().find(|x| x.0 == at).unwrap().1;
            let cell = t.cell(&format!("{d} / {c}"), col);
            let what = format!("{prefix}: {d} / {c} at {col}");
            assert_eq!(cell.ours, fmt_sig3(num(&r["median"])), "{what}");
            // "held k/n, p05–p95; lost: key n, …"
            let seeds = r["seeds"].as_u64().unwrap();
            let held = (r["held_frac"].as_f64().unwrap() * seeds as f64).round() as u64;
            let detail = &cell.extras[0];
            let (head, lost) = detail.split_once("; lost: ").map_or((detail.as_str(), None), |(a, b)| (a, Some(b)));
            let (count, range) = head.split_once(", ").map_or((head, None), |(a, b)| (a, Some(b)));
            assert_eq!(count, format!("held {held}/{seeds}"), "{what}");
            match (num(&r["p05"]), num(&r["p95"])) {
                (Some(a), Some(b)) => {
                    assert_eq!(range, Some(format!("{}–{}", fmt_sig3(Some(a)), fmt_sig3(Some(b))).as_str()), "{what}")
                }
                _ => assert_eq!(range, None, "{what}"),
            }
            let failures: Vec<String> = r["failures"]
                .as_array()
                .unwrap()
                .iter()
                .map(|f| format!("{} {}", f[0].as_str().unwrap(), f[1].as_u64().unwrap()))
                .collect();
            assert_eq!(
                lost.map(|l| l.split(", ").map(str::to_string).collect::<Vec<_>>()).unwrap_or_default(),
                failures,
                "{what}"
            );
            checked += 1;
        }
    }
    // Every cell of every table was compared (a vacuous loop would pass).
    let expected = 4 * 4 + 4 + 2 * 7 + 7 + 2 * 2 + 2;
    assert!(checked >= expected + 2 * 4 * 9, "only {checked} cells compared");
}

#[test]
fn every_row_of_the_claims_ledger_is_the_claim_in_claims_json_in_both_documents() {
    let _user = SharedRunUser;
    let (out, _) = quick_all();
    let (md, html) = (
        std::fs::read_to_string(out.join("report.md")).unwrap(),
        std::fs::read_to_string(out.join("report.html")).unwrap(),
    );
    let claims = read_json(&out.join("claims/claims.json"));
    let claims = claims["claims"].as_array().unwrap();
    let t = both(&md, &html, "The claims ledger", false);
    // The claim itself is the row's label; nine columns follow it.
    assert_eq!(t.columns[0], "paper");
    assert_eq!(t.columns.len(), 9, "{:?}", t.columns);
    assert_eq!(t.rows.len(), claims.len(), "one row per claim");
    let interval = |o: &serde_json::Value| match num(&o["median"]) {
        Some(m) => {
            format!("{} [{}, {}]", fmt_stat(m), fmt_stat(num(&o["p05"]).unwrap()), fmt_stat(num(&o["p95"]).unwrap()))
        }
        None => "N/A".into(),
    };
    for (c, (label, cells)) in claims.iter().zip(&t.rows) {
        let id = c["id"].as_str().unwrap();
        let cell: Vec<&str> = cells.iter().map(|x| x.ours.as_str()).collect();
        assert_eq!(*label, format!("{id} ({})", c["paper"].as_str().unwrap().to_uppercase()));
        assert_eq!(cell[0], num(&c["paper_value"]).map_or("—".into(), fmt_stat), "{id}: paper value");
        assert_eq!(cell[1], c["test"]["rule"].as_str().unwrap(), "{id}: test");
        let verdict = format!("{} · {}", c["verdict"].as_str().unwrap(), c["effect"].as_str().unwrap());
        assert_eq!(cell[2], verdict, "{id}: verdict");
        assert_eq!(cell[3], interval(&c["ours"]), "{id}: ours");
        let n = &c["counts"];
        assert!(
            cell[4].starts_with(&format!("feasible {} of {}; compared {}", n["feasible"], n["draws"], n["compared"])),
            "{id}: {}",
            cell[4]
        );
        let cal = &c["calibrated"];
        let target = if c["calibration_target"] == true { " (its target)" } else { "" };
        assert_eq!(
            cell[5],
            format!("{} · {}{target}", cal["verdict"].as_str().unwrap(), cal["effect"].as_str().unwrap()),
            "{id}"
        );
        assert_eq!(cell[6], interval(&cal["ours"]), "{id}: calibrated ours");
        assert!(
            cell[7].starts_with(&format!(
                "accepted {}, feasible {} of {}",
                cal["counts"]["accepted"], cal["counts"]["feasible"], cal["counts"]["draws"]
            )),
            "{id}: {}",
            cell[7]
        );
        for j in [c, cal] {
            for d in j["deciding"].as_array().unwrap() {
                let named = format!("{} ({:+.2})", d["unknown"].as_str().unwrap(), num(&d["effect"]).unwrap());
                assert!(cell[8].contains(&named), "{id}: {named} not in {:?}", cell[8]);
            }
        }
        if c["deciding"].as_array().unwrap().is_empty() && cal["deciding"].as_array().unwrap().is_empty() {
            assert_eq!(cell[8], "—", "{id}");
        }
    }
    // The paragraph's counts are the table's.
    let tally = |f: &dyn Fn(&serde_json::Value) -> &serde_json::Value| {
        ["holds", "fails", "no-difference", "untestable", "depends"]
            .iter()
            .map(|v| format!("{} {v}", claims.iter().filter(|c| f(c) == v).count()))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let counts = format!(
        "Prior ledger: {}. Calibrated ledger: {}.",
        tally(&|c| &c["verdict"]),
        tally(&|c| &c["calibrated"]["verdict"])
    );
    assert!(md.contains(&counts) && html.contains(&counts), "{counts}");
}
