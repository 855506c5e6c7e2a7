//! The self-contained HTML report of a benchmark: settings, version, machine, timings, the
//! summary and per-class tables, the plots (inline SVG) and every pair's numbers.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use super::results::{Aggregate, Row, STABLE_HEADINGS};

/// Everything the report shows.
pub struct Report<'a> {
    /// Title (the pairs file).
    pub title: String,
    /// Settings as (name, value).
    pub settings: Vec<(String, String)>,
    /// Wall times as (what, seconds).
    pub timings: Vec<(String, f64)>,
    /// All correspondence rows.
    pub rows: &'a [Row],
    /// Their aggregate.
    pub all: &'a Aggregate,
    /// Per class.
    pub classes: &'a BTreeMap<String, Aggregate>,
    /// Symmetry maps, their aggregate and per class.
    pub symmetry: Option<(&'a [Row], &'a Aggregate, &'a BTreeMap<String, Aggregate>)>,
    /// Inline SVG plots with captions.
    pub plots: Vec<(String, String)>,
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The machine, as one line: CPU model and core count.
pub fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    format!("{cpu}, {cores} threads, {}", std::env::consts::OS)
}

fn aggregate_row(html: &mut String, name: &str, a: &Aggregate) {
    let _ = write!(
        html,
        "<tr><td>{}</td><td>{}</td><td>{:.4}</td><td>{:.1} %</td><td>{:.4}</td><td>{:.1} %</td><td>{}</td><td>{:.3}</td></tr>",
        esc(name),
        a.maps,
        a.mean_forgiven,
        a.within_forgiven * 100.0,
        a.mean_counted,
        a.within_counted * 100.0,
        a.flips,
        a.c_xy
    );
}

const AGG_HEAD: &str = "<tr><th></th><th>maps</th><th>mean error (flips forgiven)</th><th>≤ 0.25</th><th>mean error (flips counted)</th><th>≤ 0.25</th><th>flips</th><th>mean C_XY</th></tr>";

/// Renders the report.
pub fn html(r: &Report<'_>) -> String {
    let mut h = String::new();
    let _ = write!(
        h,
        "<!doctype html><html><head><meta charset=\"utf-8\"><title>{t}</title><style>\
         body{{font-family:sans-serif;max-width:1000px;margin:2em auto;color:#222}}\
         table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #ccc;padding:3px 8px;text-align:right}}\
         th{{background:#f2f2f2}}td:first-child{{text-align:left}}figure{{margin:1em 0}}\
         </style></head><body><h1>isoscope benchmark: {t}</h1>",
        t = esc(&r.title)
    );
    let _ = write!(
        h,
        "<p>isoscope {} — {} — {}</p>",
        env!("CARGO_PKG_VERSION"),
        esc(&machine()),
        esc(&chrono_free_now())
    );
    h.push_str("<h2>Summary</h2><table>");
    h.push_str(AGG_HEAD);
    aggregate_row(&mut h, "all pairs", r.all);
    for (c, a) in r.classes {
        aggregate_row(&mut h, c, a);
    }
    h.push_str("</table>");
    if r.all.stable.is_some() {
        h.push_str("<h2>Stable regions</h2><table><tr><th></th>");
        for heading in STABLE_HEADINGS {
            let _ = write!(h, "<th>{}</th>", esc(heading));
        }
        h.push_str("</tr>");
        for (name, a) in std::iter::once(("all pairs", r.all))
            .chain(r.classes.iter().map(|(c, a)| (c.as_str(), a)))
        {
            if let Some(cells) = a.stable_cells() {
                let _ = write!(h, "<tr><td>{}</td>", esc(name));
                for cell in cells {
                    let _ = write!(h, "<td>{}</td>", esc(&cell));
                }
                h.push_str("</tr>");
            }
        }
        h.push_str("</table><p>S_XY at ε from Y's spectrum; a point counts as distorted where the true map changes its ring distances at 0.1 √area by over 15 %; the AUCs rank the points' stability (and local distortion under the map found) against that.</p>");
    }
    if let Some((_, all, classes)) = r.symmetry {
        h.push_str("<h2>Symmetry maps</h2><table><tr><th></th><th>shapes</th><th>mean error</th><th>≤ 0.25</th><th>mean ε</th></tr>");
        for (name, a) in
            std::iter::once(("all shapes", all)).chain(classes.iter().map(|(c, a)| (c.as_str(), a)))
        {
            let _ = write!(
                h,
                "<tr><td>{}</td><td>{}</td><td>{:.4}</td><td>{:.1} %</td><td>{}</td></tr>",
                esc(name),
                a.maps,
                a.mean_forgiven,
                a.within_forgiven * 100.0,
                a.epsilon.map_or_else(|| "–".into(), |e| format!("{e:.4}"))
            );
        }
        h.push_str("</table>");
    }
    h.push_str("<p>Errors are d_Y(π(p), π_gt(p)) / √area(Y) on the ground-truth points; “flips forgiven” measures a map against the left/right flip of the truth when that is closer (and counts it in “flips”).</p>");
    for (caption, svg) in &r.plots {
        let _ = write!(
            h,
            "<figure>{svg}<figcaption>{}</figcaption></figure>",
            esc(caption)
        );
    }
    h.push_str("<h2>Settings</h2><table>");
    for (k, v) in &r.settings {
        let _ = write!(
            h,
            "<tr><td>{}</td><td style=\"text-align:left\">{}</td></tr>",
            esc(k),
            esc(v)
        );
    }
    h.push_str("</table><h2>Timings</h2><table>");
    for (k, s) in &r.timings {
        let _ = write!(h, "<tr><td>{}</td><td>{s:.1} s</td></tr>", esc(k));
    }
    h.push_str("</table><h2>Pairs</h2><table><tr><th>X</th><th>Y</th><th>points</th><th>error (forgiven)</th><th>≤ 0.25</th><th>error (counted)</th><th>flip</th><th>C_XY (ε for a symmetry map)</th><th>distortion</th><th>s</th></tr>");
    for row in r.rows.iter().chain(r.symmetry.map(|s| s.0).unwrap_or(&[])) {
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{:.4}</td><td>{:.1} %</td><td>{:.4}</td><td>{}</td><td>{:.3}</td><td>{:.4}</td><td>{:.1}</td></tr>",
            esc(&row.a),
            if row.b.is_empty() {
                "(symmetry)".into()
            } else {
                esc(&row.b)
            },
            row.points,
            row.mean_forgiven,
            row.within_forgiven * 100.0,
            row.mean_counted,
            if row.flipped { "yes" } else { "" },
            row.epsilon.unwrap_or(row.c_xy),
            row.distortion,
            row.seconds
        );
    }
    h.push_str("</table></body></html>\n");
    h
}

/// The current UTC time as `YYYY-MM-DD HH:MM UTC` (from the system clock, no date crate).
fn chrono_free_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let days = (secs / 86400) as i64;
    let (hh, mm) = ((secs % 86400) / 3600, (secs % 3600) / 60);
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02} {hh:02}:{mm:02} UTC")
}
