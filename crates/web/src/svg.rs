//! Charts and the schematic map, drawn on the server as SVG: a time-series chart with
//! horizontal threshold lines, a spectrum with a shaded band and a marked peak, and the
//! bridges placed by their registry coordinates. Colours are presentation attributes (the
//! content security policy allows no inline styles).

use crate::html::esc;

/// Distinct colours for series (trailers), in order.
pub const PALETTE: &[&str] = &[
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
    "#bcbd22", "#17becf",
];

/// The colour of series `i`.
pub fn colour(i: usize) -> &'static str {
    PALETTE[i % PALETTE.len()]
}

/// One line of a chart.
pub struct Series<'a> {
    pub name: &'a str,
    pub colour: &'a str,
    /// (x, y) points, x increasing.
    pub points: Vec<(f64, f64)>,
}

/// A horizontal line across a chart (a threshold).
pub struct HLine<'a> {
    pub name: &'a str,
    pub y: f64,
    pub colour: &'a str,
}

const W: f64 = 760.0;
const H: f64 = 240.0;
const LEFT: f64 = 60.0;
const RIGHT: f64 = 12.0;
const TOP: f64 = 14.0;
const BOTTOM: f64 = 34.0;

struct Frame {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

impl Frame {
    fn around(xs: impl Iterator<Item = f64>, ys: impl Iterator<Item = f64>) -> Option<Self> {
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for x in xs.filter(|v| v.is_finite()) {
            x0 = x0.min(x);
            x1 = x1.max(x);
        }
        for y in ys.filter(|v| v.is_finite()) {
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        if !(x0.is_finite() && y0.is_finite()) {
            return None;
        }
        if x1 <= x0 {
            x1 = x0 + 1.0;
        }
        let pad = if y1 > y0 { 0.05 * (y1 - y0) } else { 1.0 };
        Some(Self {
            x0,
            x1,
            y0: y0 - pad,
            y1: y1 + pad,
        })
    }
    fn px(&self, x: f64) -> f64 {
        LEFT + (x - self.x0) / (self.x1 - self.x0) * (W - LEFT - RIGHT)
    }
    fn py(&self, y: f64) -> f64 {
        TOP + (self.y1 - y) / (self.y1 - self.y0) * (H - TOP - BOTTOM)
    }
}

fn axes(f: &Frame, x_label: &str, y_label: &str, x_tick: &dyn Fn(f64) -> String) -> String {
    let mut s = format!(
        r##"<rect x="{LEFT}" y="{TOP}" width="{}" height="{}" fill="none" stroke="#999"/>"##,
        W - LEFT - RIGHT,
        H - TOP - BOTTOM
    );
    for k in 0..=4 {
        let x = f.x0 + (f.x1 - f.x0) * f64::from(k) / 4.0;
        let y = f.y0 + (f.y1 - f.y0) * f64::from(k) / 4.0;
        s.push_str(&format!(
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            f.px(x),
            H - BOTTOM + 14.0,
            esc(&x_tick(x))
        ));
        s.push_str(&format!(
            r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#,
            LEFT - 4.0,
            f.py(y) + 4.0,
            esc(&tick(y))
        ));
    }
    s.push_str(&format!(
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text><text x="12" y="{:.1}" text-anchor="middle" transform="rotate(-90 12 {:.1})">{}</text>"#,
        (LEFT + W - RIGHT) / 2.0,
        H - 4.0,
        esc(x_label),
        (TOP + H - BOTTOM) / 2.0,
        (TOP + H - BOTTOM) / 2.0,
        esc(y_label)
    ));
    s
}

fn tick(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-2..1e4).contains(&a) {
        format!("{v:.1e}")
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.2}")
    }
}

fn polyline(f: &Frame, s: &Series, class: &str) -> String {
    let pts: Vec<String> = s
        .points
        .iter()
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .map(|&(x, y)| format!("{:.1},{:.1}", f.px(x), f.py(y)))
        .collect();
    format!(
        r#"<polyline class="{class}" data-name="{}" fill="none" stroke="{}" stroke-width="1.5" points="{}"><title>{}</title></polyline>"#,
        esc(s.name),
        s.colour,
        pts.join(" "),
        esc(s.name)
    )
}

/// A time-series chart: `series` as lines, `hlines` as dashed lines, x ticks by `x_tick`.
/// None when there is no finite point to draw.
pub fn line_chart(
    id: &str,
    series: &[Series],
    hlines: &[HLine],
    x_label: &str,
    y_label: &str,
    x_tick: &dyn Fn(f64) -> String,
) -> Option<String> {
    let f = Frame::around(
        series.iter().flat_map(|s| s.points.iter().map(|p| p.0)),
        series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.1))
            .chain(hlines.iter().map(|h| h.y)),
    )?;
    let mut s = format!(
        r#"<svg id="{}" xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {W} {H}" width="{W}" height="{H}" role="img">"#,
        esc(id)
    );
    s.push_str(&axes(&f, x_label, y_label, x_tick));
    for h in hlines.iter().filter(|h| h.y.is_finite()) {
        s.push_str(&format!(
            r#"<line class="hline" data-name="{}" x1="{LEFT}" x2="{:.1}" y1="{y:.1}" y2="{y:.1}" stroke="{}" stroke-dasharray="6 4"><title>{}</title></line>"#,
            esc(h.name),
            W - RIGHT,
            h.colour,
            esc(h.name),
            y = f.py(h.y)
        ));
    }
    for line in series {
        s.push_str(&polyline(&f, line, "series"));
    }
    s.push_str("</svg>");
    Some(s)
}

/// A spectrum on a log scale: the latest PSD, the baseline's envelope (lowest and highest
/// density per bin) as a shaded area, the analysis band shaded, and the peak marked.
pub struct Spectrum<'a> {
    pub df_hz: f64,
    pub density: &'a [f64],
    /// Per-bin (lowest, highest) density of the baseline's crossings, same bins.
    pub envelope: Option<Vec<(f64, f64)>>,
    pub band_hz: Option<[f64; 2]>,
    pub peak_hz: Option<f64>,
}

/// Draws a [`Spectrum`]; None when it has no positive density.
pub fn spectrum(id: &str, sp: &Spectrum) -> Option<String> {
    let log = |v: f64| if v > 0.0 { Some(v.log10()) } else { None };
    let pts: Vec<(f64, f64)> = sp
        .density
        .iter()
        .enumerate()
        .filter_map(|(i, &d)| log(d).map(|l| (i as f64 * sp.df_hz, l)))
        .collect();
    let env: Vec<(f64, f64, f64)> = sp
        .envelope
        .iter()
        .flatten()
        .enumerate()
        .filter_map(|(i, &(lo, hi))| Some((i as f64 * sp.df_hz, log(lo)?, log(hi)?)))
        .collect();
    let f = Frame::around(
        pts.iter().map(|p| p.0),
        pts.iter()
            .map(|p| p.1)
            .chain(env.iter().flat_map(|e| [e.1, e.2])),
    )?;
    let mut s = format!(
        r#"<svg id="{}" xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {W} {H}" width="{W}" height="{H}" role="img">"#,
        esc(id)
    );
    if let Some([lo, hi]) = sp.band_hz {
        let (a, b) = (f.px(lo.max(f.x0)), f.px(hi.min(f.x1)));
        if b > a {
            s.push_str(&format!(
                r##"<rect class="band" x="{a:.1}" y="{TOP}" width="{:.1}" height="{}" fill="#e8f0fb"><title>analysis band {lo:.2}-{hi:.2} Hz</title></rect>"##,
                b - a,
                H - TOP - BOTTOM
            ));
        }
    }
    s.push_str(&axes(
        &f,
        "frequency, Hz",
        "log10 PSD, (m/s²)²/Hz",
        &|x| format!("{x:.1}"),
    ));
    if !env.is_empty() {
        let upper = env
            .iter()
            .map(|e| format!("{:.1},{:.1}", f.px(e.0), f.py(e.2)));
        let lower = env
            .iter()
            .rev()
            .map(|e| format!("{:.1},{:.1}", f.px(e.0), f.py(e.1)));
        s.push_str(&format!(
            r##"<polygon class="baseline-envelope" fill="#999" fill-opacity="0.3" stroke="none" points="{}"><title>baseline crossings, lowest to highest</title></polygon>"##,
            upper.chain(lower).collect::<Vec<_>>().join(" ")
        ));
    }
    s.push_str(&polyline(
        &f,
        &Series {
            name: "latest crossing",
            colour: "#1f77b4",
            points: pts,
        },
        "psd",
    ));
    if let Some(p) = sp
        .peak_hz
        .filter(|p| p.is_finite() && (f.x0..=f.x1).contains(p))
    {
        let x = f.px(p);
        s.push_str(&format!(
            r##"<line class="peak" x1="{x:.1}" x2="{x:.1}" y1="{TOP}" y2="{:.1}" stroke="#d62728" stroke-width="1.5"><title>peak {p:.3} Hz</title></line><text x="{:.1}" y="{:.1}">peak {p:.2} Hz</text>"##,
            H - BOTTOM,
            x + 4.0,
            TOP + 12.0,
        ));
    }
    s.push_str("</svg>");
    Some(s)
}

/// One bridge on the map.
pub struct MapPoint<'a> {
    pub id: &'a str,
    pub lat_deg: f64,
    pub lon_deg: f64,
    pub state: &'a str,
}

/// The colour of a bridge state.
pub fn state_colour(state: &str) -> &'static str {
    match state {
        "alarm" => "#b3261e",
        "warning" => "#e0a800",
        "normal" => "#2e7d32",
        _ => "#7a8a9a",
    }
}

/// A schematic map: bridges placed by latitude and longitude (equirectangular about their
/// mean latitude), coloured by state, each a link to its page. No tiles, so it works on a
/// closed network. None without bridges.
pub fn map(points: &[MapPoint]) -> Option<String> {
    if points.is_empty() {
        return None;
    }
    let lat0 = points.iter().map(|p| p.lat_deg).sum::<f64>() / points.len() as f64;
    let k = lat0.to_radians().cos();
    let xy: Vec<(f64, f64)> = points.iter().map(|p| (p.lon_deg * k, p.lat_deg)).collect();
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in &xy {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    let span = (x1 - x0).max(y1 - y0).max(1e-3);
    let (mw, mh, m) = (480.0, 360.0, 30.0);
    let scale = ((mw - 2.0 * m) / span).min((mh - 2.0 * m) / span);
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let mut s = format!(
        r##"<svg id="map" xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {mw} {mh}" width="{mw}" height="{mh}" role="img"><rect width="{mw}" height="{mh}" fill="#f4f7f9"/>"##
    );
    for (p, &(x, y)) in points.iter().zip(&xy) {
        let px = mw / 2.0 + (x - cx) * scale;
        let py = mh / 2.0 - (y - cy) * scale;
        s.push_str(&format!(
            r##"<a href="/bridges/{}"><circle class="bridge" data-bridge="{}" data-state="{}" cx="{px:.1}" cy="{py:.1}" r="7" fill="{}" stroke="#222"><title>{} ({})</title></circle><text x="{:.1}" y="{:.1}">{}</text></a>"##,
            crate::html::url(p.id),
            esc(p.id),
            esc(p.state),
            state_colour(p.state),
            esc(p.id),
            esc(p.state),
            px + 9.0,
            py + 4.0,
            esc(p.id)
        ));
    }
    s.push_str(&format!(
        r#"<text x="8" y="{:.1}">schematic: {:.2} km across</text></svg>"#,
        mh - 8.0,
        mw / scale * 111.2
    ));
    Some(s)
}
