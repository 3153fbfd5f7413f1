//! The paper's LQR-3D gain as printed (Eq. 98) and how a computed entry is compared with it:
//! the paper rounds some entries and truncates most (-0.5774 is printed -0.57).

/// Eq. 98 as printed (paper Section 4), rows the wheels, columns `[q, q']`.
pub const PRINTED: [[f64; 10]; 3] = [
    [0.0, -1.05, 10.69, 0.0, -0.57, 0.0, -1.87, 2.79, 0.0, -0.58],
    [0.91, 0.52, -5.34, 9.25, -0.57, 1.62, 0.93, -1.37, 2.41, -0.58],
    [-0.91, 0.5270, -5.3461, -9.25, -0.57, -1.62, 0.93, -1.39, -2.41, -0.58],
];

/// Number of decimals printed in an entry of Eq. 98 (at least 2).
pub fn printed_decimals(printed: f64) -> i32 {
    let s = format!("{printed}");
    s.split('.').nth(1).map_or(0, |d| d.len() as i32).max(2)
}

/// Whether `printed` is `computed` rounded or truncated to the printed digits.
pub fn agrees_to_printed_digits(computed: f64, printed: f64) -> bool {
    let scale = 10f64.powi(printed_decimals(printed));
    let rounded = (computed * scale).round() / scale;
    let truncated = (computed * scale).trunc() / scale;
    (rounded - printed).abs() < 1e-9 || (truncated - printed).abs() < 1e-9
}

/// Whether the paper truncated `computed` to print `printed` (truncation and rounding differ).
pub fn truncated_to(computed: f64, printed: f64) -> bool {
    let scale = 10f64.powi(printed_decimals(printed));
    let truncated = (computed * scale).trunc() / scale;
    (truncated - printed).abs() < 1e-9
        && ((computed * scale).round() / scale - printed).abs() > 1e-9
}
