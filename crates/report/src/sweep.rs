//! Figures of a sweep: a histogram of each metric, and the metric over the
//! varied parameters — against the first varied key (one key) or as a map
//! over the first two (points coloured by the metric's quintile) — with the
//! failed samples marked.

use neuroctl_sim::sweep::{failed, flatten, SweepOutput};

use crate::figures::{Figure, Panel, Series, Style};

/// A file-name-safe version of a metric name.
pub fn slug(s: &str) -> String {
    s.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '_' }).collect()
}

/// `(x, y)` bin centres and counts of a 20-bin histogram, and the bin width.
pub fn histogram(values: &[f64], bins: usize) -> (Vec<f64>, Vec<f64>, f64) {
    let (lo, hi) = values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(*v), b.max(*v)));
    if values.is_empty() || !lo.is_finite() {
        return (Vec::new(), Vec::new(), 1.0);
    }
    let width = if hi > lo { (hi - lo) / bins as f64 } else { lo.abs().max(1e-12) * 0.1 };
    let mut counts = vec![0.0; bins];
    for v in values {
        let i = (((v - lo) / width) as usize).min(bins - 1);
        counts[i] += 1.0;
    }
    ((0..bins).map(|i| lo + (i as f64 + 0.5) * width).collect(), counts, width)
}

/// The sweep's figures.
pub fn figures(out: &SweepOutput) -> Vec<Figure> {
    let keys: Vec<String> = out.spec.vary.iter().filter_map(|v| v.keys.first().cloned()).collect();
    let mut figs = Vec::new();
    for metric in out.summary.metrics.keys() {
        let mut ok_x = Vec::new();
        let mut ok_y = Vec::new();
        let mut ok_v = Vec::new();
        let mut bad_x = Vec::new();
        let mut bad_y = Vec::new();
        for s in &out.samples {
            let v = flatten(&s.metrics).into_iter().find(|(k, _)| k == metric).and_then(|(_, v)| v);
            let px = keys.first().and_then(|k| s.params.get(k)).copied().unwrap_or(s.index as f64);
            let py = keys.get(1).and_then(|k| s.params.get(k)).copied();
            match (v, failed(s) && v.is_none()) {
                (Some(v), _) => {
                    ok_x.push(px);
                    ok_y.push(py.unwrap_or(v));
                    ok_v.push(v);
                }
                (None, _) => {
                    bad_x.push(px);
                    bad_y.push(py.unwrap_or(f64::NAN));
                }
            }
        }
        let (hx, hy, w) = histogram(&ok_v, 20);
        let mut panels = vec![Panel {
            title: format!("(a) distribution over {} samples with a value", ok_v.len()),
            x_label: metric.clone(),
            y_label: "samples".into(),
            series: vec![Series { label: "count".into(), x: hx, y: hy, color: 1, style: Style::Bars(w) }],
            equal_aspect: false,
        }];
        if let Some(k0) = keys.first() {
            let mut series = Vec::new();
            if keys.len() >= 2 {
                // A map over two keys: points in five quintile classes of the metric.
                let mut sorted = ok_v.clone();
                sorted.sort_by(|a, b| a.total_cmp(b));
                let edge = |q: f64| neuroctl_sim::sweep::quantile(&sorted, q);
                let edges: Vec<f64> =
                    if sorted.is_empty() { Vec::new() } else { (0..=5).map(|i| edge(i as f64 / 5.0)).collect() };
                for c in 0..edges.len().saturating_sub(1) {
                    let (lo, hi) = (edges[c], edges[c + 1]);
                    let idx: Vec<usize> = (0..ok_v.len())
                        .filter(|&i| ok_v[i] >= lo && (ok_v[i] < hi || (c == 4 && ok_v[i] <= hi)))
                        .collect();
                    series.push(Series {
                        label: format!("{lo:.3e} … {hi:.3e}"),
                        x: idx.iter().map(|&i| ok_x[i]).collect(),
                        y: idx.iter().map(|&i| ok_y[i]).collect(),
                        color: c + 1,
                        style: Style::Points,
                    });
                }
            } else {
                series.push(Series {
                    label: "sample".into(),
                    x: ok_x.clone(),
                    y: ok_y.clone(),
                    color: 1,
                    style: Style::Points,
                });
            }
            if !bad_x.is_empty() {
                // Failures: at their parameters (two keys) or, with no value
                // to plot against one key, at the lowest value.
                let floor = ok_y.iter().cloned().fold(f64::INFINITY, f64::min);
                let y: Vec<f64> = bad_y
                    .iter()
                    .map(|v| {
                        if v.is_finite() {
                            *v
                        } else if floor.is_finite() {
                            floor
                        } else {
                            0.0
                        }
                    })
                    .collect();
                // The legend says where they are drawn.
                let place = if keys.len() >= 2 { "at their parameters" } else { "no value: drawn at the lowest value" };
                series.push(Series {
                    label: format!("failed ({}), {place}", bad_x.len()),
                    x: bad_x.clone(),
                    y,
                    // Black: colours 1–5 are the quintiles'.
                    color: 0,
                    style: Style::Crosses,
                });
            }
            let (title, y_label) = if keys.len() >= 2 {
                (format!("(b) {metric} over {k0} and {}", keys[1]), keys[1].clone())
            } else {
                (format!("(b) {metric} against {k0}"), metric.clone())
            };
            panels.push(Panel { title, x_label: k0.clone(), y_label, series, equal_aspect: false });
        }
        figs.push(Figure {
            name: format!("sweep-{}", slug(metric)),
            title: format!("Sweep of {} with {} — {metric}", out.scenario, out.controller),
            panels,
            contour_left: false,
        });
    }
    figs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_counts_every_value_once() {
        let v: Vec<f64> = (0..1000).map(|i| (i % 37) as f64).collect();
        let (x, y, w) = histogram(&v, 20);
        assert_eq!(x.len(), 20);
        assert_eq!(y.iter().sum::<f64>(), 1000.0);
        assert!((w - 36.0 / 20.0).abs() < 1e-12);
        let (_, y, _) = histogram(&[2.0; 5], 20);
        assert_eq!(y.iter().sum::<f64>(), 5.0);
        assert_eq!(slug("ss_max_sq_err_mm2@1mm"), "ss_max_sq_err_mm2_1mm");
    }

    #[test]
    fn the_failures_of_a_two_key_map_have_a_colour_no_quintile_has() {
        let spec: neuroctl_sim::sweep::SweepSpec = serde_json::from_value(serde_json::json!({
            "scenario": "maglev-sine-10hz", "controller": "pid", "set": [], "samples": 20, "grid": false, "seed": 1,
            "vary": [{"keys": ["plant.mass_kg"], "dist": {"Uniform": [0.5, 1.0]}},
                     {"keys": ["sensor.noise_v_rms"], "dist": {"Uniform": [0.0, 0.006]}}]
        }))
        .unwrap();
        let samples = (0..20)
            .map(|i| {
                let lost = i % 4 == 0;
                neuroctl_sim::sweep::SampleResult {
                    index: i,
                    params: [("plant.mass_kg".to_string(), 0.5 + 0.02 * i as f64), ("sensor.noise_v_rms".to_string(), 3e-4 * i as f64)]
                        .into(),
                    status: "ok".into(),
                    reason: None,
                    metrics: serde_json::json!({
                        "failure": if lost { serde_json::json!("limit-cycle") } else { serde_json::Value::Null },
                        "ss_max_sq_err_mm2": if lost { serde_json::Value::Null } else { serde_json::json!(1e-3 * i as f64) },
                    }),
                }
            })
            .collect();
        let out = SweepOutput::new(&spec, samples, None);
        let fig = figures(&out).into_iter().find(|f| f.name == "sweep-ss_max_sq_err_mm2").unwrap();
        let map = &fig.panels[1].series;
        let failed = map.iter().find(|s| s.label.starts_with("failed (5)")).expect("the failures are drawn");
        let quintiles: Vec<&Series> = map.iter().filter(|s| !s.label.starts_with("failed")).collect();
        assert_eq!(quintiles.len(), 5);
        for q in quintiles {
            assert_ne!(
                q.color % crate::figures::PALETTE.len(),
                failed.color % crate::figures::PALETTE.len(),
                "{}",
                q.label
            );
        }
    }
}
