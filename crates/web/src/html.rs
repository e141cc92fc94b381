//! HTML text: escaping, the page frame (navigation, the signed-in account, the logout form)
//! and the error page. Pages are plain strings built on the server; every value from the
//! database or a request goes through [`esc`].

use axum::http::StatusCode;
use axum::response::Html;

use crate::auth::Session;

/// Escapes text for an HTML element or a quoted attribute.
pub fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

/// Percent-encodes a path segment or query value.
pub fn url(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for b in s.bytes() {
        if b.is_ascii_alphanumeric() || matches!(b, b'-' | b'_' | b'.' | b'~') {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

/// A number with `digits` decimals, or an em dash for none or not finite.
pub fn num(v: Option<f64>, digits: usize) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.digits$}"),
        _ => "\u{2014}".to_owned(),
    }
}

/// The hidden CSRF field of a form.
pub fn csrf_field(token: &str) -> String {
    format!(
        r#"<input type="hidden" name="csrf" value="{}">"#,
        esc(token)
    )
}

fn head(title: &str) -> String {
    format!(
        "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\
         <title>{} \u{2014} driveby</title><link rel=\"stylesheet\" href=\"/static/style.css\">\
         </head>",
        esc(title)
    )
}

/// A page for a signed-in account: navigation, who is signed in, the logout button, `body`.
pub fn frame(title: &str, s: &Session, body: &str) -> Html<String> {
    let admin = if s.role >= crate::auth::Role::Admin {
        r#"<a href="/admin/users">Accounts</a>"#
    } else {
        ""
    };
    Html(format!(
        "{}<body><header><nav><a href=\"/bridges\">Bridges</a><a href=\"/alarms\">Alarms</a>\
         <a href=\"/trailers\">Trailers</a>{admin}</nav>\
         <form method=\"post\" action=\"/logout\" class=\"who\"><span id=\"who\">{} ({}, fleet {})</span>{}\
         <button type=\"submit\" id=\"logout\">Log out</button></form></header>\
         <main><h1>{}</h1>{body}</main></body></html>",
        head(title),
        esc(&s.username),
        s.role.name(),
        esc(&s.fleet),
        csrf_field(&s.csrf),
        esc(title),
    ))
}

/// A page without an account (login).
pub fn bare_page(title: &str, body: &str) -> Html<String> {
    Html(format!(
        "{}<body><main class=\"bare\"><h1>{}</h1>{body}</main></body></html>",
        head(title),
        esc(title)
    ))
}

/// The page of a refused or failed request.
pub fn error_page(status: StatusCode, message: &str) -> Html<String> {
    bare_page(
        &format!(
            "{} {}",
            status.as_u16(),
            status.canonical_reason().unwrap_or("")
        ),
        &format!(
            "<p class=\"error\">{}</p><p><a href=\"/bridges\">Bridges</a></p>",
            esc(message)
        ),
    )
}

/// The style sheet (served from /static/style.css: the CSP allows no inline styles).
pub const STYLE: &str = "\
body{font-family:system-ui,sans-serif;margin:0;color:#1b1f24;background:#fafafa}\
header{display:flex;justify-content:space-between;align-items:center;background:#23395d;color:#fff;padding:.4em 1em}\
header a{color:#fff;margin-right:1.2em;text-decoration:none;font-weight:600}\
header .who{margin:0;display:flex;gap:.8em;align-items:center}\
main{padding:1em 1.5em;max-width:1200px}main.bare{max-width:420px;margin:3em auto}\
table{border-collapse:collapse;margin:.5em 0 1.5em}th,td{border-bottom:1px solid #ddd;padding:.25em .6em;text-align:left}\
th a{color:inherit}td.n{text-align:right;font-variant-numeric:tabular-nums}\
.state-alarm{color:#fff;background:#b3261e;padding:0 .4em;border-radius:3px}\
.state-warning{background:#f2c14e;padding:0 .4em;border-radius:3px}\
.state-normal{background:#b7e1b0;padding:0 .4em;border-radius:3px}\
.state-learning{background:#dde3ea;padding:0 .4em;border-radius:3px}\
.error{color:#b3261e}.note{color:#555}.flag{color:#8a4b00}\
form.inline{display:inline}label{display:block;margin:.4em 0}\
svg{background:#fff;border:1px solid #ccc;margin:.3em 0}svg text{font-size:11px;fill:#333}\
.legend span{margin-right:1em}.swatch{display:inline-block;width:.8em;height:.8em;margin-right:.3em}\
pre{background:#fff;border:1px solid #ddd;padding:.6em;overflow:auto;max-height:40em}\
";
