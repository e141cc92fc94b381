//! The crossing CSV: header row, SI units, vertical quantities positive upward.

use std::io::Write;

use driveby_vbi::Crossing;

/// Column names in order: t_s, x_front_m, four per axle, the two mid-span channels, then extras.
pub fn header(axles: usize) -> Vec<String> {
    let mut cols = vec!["t_s".to_string(), "x_front_m".to_string()];
    for i in 1..=axles {
        for q in ["accel_mps2", "contact_force_n", "road_m", "bridge_defl_m"] {
            cols.push(format!("axle{i}_{q}"));
        }
    }
    cols.push("bridge_midspan_disp_m".into());
    cols.push("bridge_midspan_accel_mps2".into());
    cols.push("speed_mps".into());
    cols
}

/// Writes the whole crossing.
pub fn write(out: &mut impl Write, c: &Crossing) -> std::io::Result<()> {
    writeln!(out, "{}", header(c.axles.len()).join(","))?;
    let mut line = String::with_capacity(64 + 80 * c.axles.len());
    for k in 0..c.len() {
        line.clear();
        push(&mut line, c.t_s[k]);
        push(&mut line, c.x_front_m[k]);
        for a in &c.axles {
            push(&mut line, a.accel_mps2[k]);
            push(&mut line, a.contact_force_n[k]);
            push(&mut line, a.road_m[k]);
            push(&mut line, a.bridge_defl_m[k]);
        }
        push(&mut line, c.midspan_disp_m[k]);
        push(&mut line, c.midspan_accel_mps2[k]);
        push(&mut line, c.speed_mps[k]);
        line.pop();
        writeln!(out, "{line}")?;
    }
    Ok(())
}

fn push(line: &mut String, v: f64) {
    use std::fmt::Write as _;
    // Shortest representation that reads back to the same f64.
    let _ = write!(line, "{v},");
}
