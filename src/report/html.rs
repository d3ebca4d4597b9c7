//! Small HTML pieces of the report: escaping, numbers as a person reads them, embedded images,
//! and the page's head with its inline style (nothing is fetched).

use base64::Engine as _;

/// Text made safe for HTML content and attribute values.
pub fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// A PNG as a `data:` URI, so the page carries its pictures.
pub fn data_uri(png: &[u8]) -> String {
    format!("data:image/png;base64,{}", base64::engine::general_purpose::STANDARD.encode(png))
}

/// Metres as millimetres with one decimal; "-" for a value not measured (NaN).
pub fn mm(m: f64) -> String {
    if m.is_finite() {
        format!("{:.1}", m * 1e3)
    } else {
        "-".into()
    }
}

/// Like [`mm`] with an explicit sign.
pub fn signed_mm(m: f64) -> String {
    if m.is_finite() {
        format!("{:+.1}", m * 1e3)
    } else {
        "-".into()
    }
}

/// A fraction as a whole percentage.
pub fn pct(f: f64) -> String {
    if f.is_finite() {
        format!("{:.0} %", f * 100.0)
    } else {
        "-".into()
    }
}

pub fn opt(v: Option<f64>, decimals: usize) -> String {
    v.map_or_else(|| "-".to_string(), |v| format!("{v:.decimals$}"))
}

const STYLE: &str = "body{font-family:system-ui,sans-serif;margin:1.5em;color:#222;max-width:1400px}\
h1{font-size:1.6em}h2{border-top:2px solid #ccc;padding-top:.6em;margin-top:1.6em}small{color:#666;font-weight:normal}\
table{border-collapse:collapse;margin:.6em 0;font-size:.9em}th,td{border:1px solid #ccc;padding:.25em .5em;\
text-align:right}th{background:#f1f1f1}caption{font-weight:bold;text-align:left;padding:.3em 0}\
tr.ok td{background:#eaf6ec}tr.warn td{background:#fff4dc}tr.bad td{background:#fde4e4}tr.missing td{background:#eee;color:#777}\
p.bad{color:#a00;font-weight:bold}ul.warnings li{color:#8a5a00}.meta{color:#555;font-size:.9em}\
figure{margin:.8em 0}img{max-width:100%;height:auto;border:1px solid #ddd}figcaption{color:#555;font-size:.9em}\
.cols{display:flex;gap:2em;flex-wrap:wrap}code{background:#f4f4f4;padding:0 .2em}";

/// The page's start: doctype, charset, title and the inline style.
pub fn head(title: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title>\
         <meta name=\"generator\" content=\"filament-qc {}\"><style>{STYLE}</style></head><body>\n",
        esc(title),
        env!("CARGO_PKG_VERSION")
    )
}

pub fn foot() -> String {
    "<footer class=\"meta\">Written by filament-qc. Self-contained: every picture is embedded.</footer>\
     </body></html>\n"
        .into()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_and_formats() {
        assert_eq!(esc("<a href=\"x\">&'</a>"), "&lt;a href=&quot;x&quot;&gt;&amp;&#39;&lt;/a&gt;");
        assert_eq!(
            (mm(0.0581), mm(f64::NAN), signed_mm(0.0021), pct(0.434)),
            ("58.1".into(), "-".into(), "+2.1".into(), "43 %".into())
        );
        assert_eq!(data_uri(b"ab"), "data:image/png;base64,YWI=");
        assert!(!head("t").contains("http"), "the page fetches nothing");
    }
}
