//! DBC unit strings to the units the typed records use, so a DBC may say `km/h` or `g` and the
//! records still come out in m/s and m/s² without the code assuming any one unit.

/// The kind of quantity a record field holds, with the unit the field is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// m/s².
    Acceleration,
    /// m/s.
    Speed,
    /// Degrees (angles and geographic coordinates).
    AngleDeg,
    /// Degrees Celsius.
    TemperatureC,
    /// Hz.
    Frequency,
    /// A count, code or bit field: the DBC unit must be empty.
    Count,
}

impl Quantity {
    /// Units accepted for this quantity, for error messages.
    pub fn accepted(self) -> &'static str {
        match self {
            Self::Acceleration => "m/s^2, m/s2, g, mg",
            Self::Speed => "m/s, km/h, mph",
            Self::AngleDeg => "deg, rad",
            Self::TemperatureC => "degC, C",
            Self::Frequency => "Hz, kHz",
            Self::Count => "(empty)",
        }
    }
}

/// Factor that turns a value in `unit` into the quantity's record unit, `None` if `unit` is not one.
pub fn scale_to_record_unit(unit: &str, quantity: Quantity) -> Option<f64> {
    let unit = unit.trim();
    let scale = match (quantity, unit) {
        (Quantity::Acceleration, "m/s^2" | "m/s2" | "m/s\u{b2}") => 1.0,
        (Quantity::Acceleration, "g") => 9.806_65,
        (Quantity::Acceleration, "mg") => 9.806_65e-3,
        (Quantity::Speed, "m/s") => 1.0,
        (Quantity::Speed, "km/h" | "kph") => 1.0 / 3.6,
        (Quantity::Speed, "mph") => 0.447_04,
        (Quantity::AngleDeg, "deg" | "\u{b0}") => 1.0,
        (Quantity::AngleDeg, "rad") => 180.0 / std::f64::consts::PI,
        (Quantity::TemperatureC, "degC" | "C" | "\u{b0}C") => 1.0,
        (Quantity::Frequency, "Hz") => 1.0,
        (Quantity::Frequency, "kHz") => 1000.0,
        (Quantity::Count, "") => 1.0,
        _ => return None,
    };
    Some(scale)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn converts_common_units() {
        assert_eq!(
            scale_to_record_unit("m/s^2", Quantity::Acceleration),
            Some(1.0)
        );
        let kmh = scale_to_record_unit("km/h", Quantity::Speed).expect("km/h is a speed");
        assert!((36.0 * kmh - 10.0).abs() < 1e-12);
        assert_eq!(scale_to_record_unit("km/h", Quantity::Acceleration), None);
        assert_eq!(scale_to_record_unit("rpm", Quantity::Count), None);
    }
}
