//! Table 2 of the paper (ISE, ITSE, IAE, ITAE per output and controller) as Markdown and CSV,
//! and the tilt, arrival, torque and QP-fallback figures beside it.

use super::metrics::RunMetrics;
use sim::metrics::OUTPUTS;
use std::fmt::Write as _;

/// One controller's column of the tables: its label (`HSMC-ESO`, ...) and metrics.
#[derive(Clone, Copy, Debug)]
pub struct Entry<'a> {
    /// Controller label.
    pub controller: &'a str,
    /// Its run's metrics.
    pub metrics: &'a RunMetrics,
}

/// Header of the CSV file.
pub const CSV_HEADER: &str = "output,controller,ise,itse,iae,itae";

/// `v` with 4 significant digits, in plain notation from 0.001 to 99999 and in scientific
/// notation outside (the paper mixes both).
pub fn significant(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let magnitude = v.abs().log10().floor() as i32;
    if (-3..5).contains(&magnitude) {
        let decimals = (3 - magnitude).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.3e}")
    }
}

/// The rows of Table 2 in the paper's order: outputs `x, y, phi_x, phi_y, phi_z`, each with
/// every controller in the given order, as `(output, controller, [ise, itse, iae, itae])`.
pub fn rows<'a>(
    entries: &'a [Entry<'a>],
) -> impl Iterator<Item = (&'static str, &'a str, [f64; 4])> {
    OUTPUTS.iter().flat_map(move |&output| {
        entries.iter().map(move |e| {
            let c = e.metrics.metrics.get(output).copied().unwrap_or_default();
            (output, e.controller, [c.ise, c.itse, c.iae, c.itae])
        })
    })
}

/// Table 2 as CSV, every value in full precision (Rust's shortest round-trip form).
pub fn csv(entries: &[Entry]) -> String {
    let mut out = format!("{CSV_HEADER}\n");
    for (output, controller, v) in rows(entries) {
        let _ = writeln!(out, "{output},{controller},{},{},{},{}", v[0], v[1], v[2], v[3]);
    }
    out
}

/// Table 2 and the tilt, arrival and torque table as Markdown (4 significant digits).
pub fn markdown(title: &str, entries: &[Entry]) -> String {
    let mut out = format!("# {title}\n\n## Tracking criteria (the paper's Table 2 layout)\n\n");
    out.push_str("| output | controller | ISE | ITSE | IAE | ITAE |\n|---|---|---|---|---|---|\n");
    for (output, controller, v) in rows(entries) {
        let [a, b, c, d] = v.map(significant);
        let _ = writeln!(out, "| {output} | {controller} | {a} | {b} | {c} | {d} |");
    }
    out.push_str(
        "\nISE = int e^2 dt, ITSE = int t e^2 dt, IAE = int |e| dt, ITAE = int t |e| dt of the \
         true output against the reference (rectangle rule on the control period); m and rad.\n",
    );
    out.push_str("\n## Tilt, arrival and wheel torques\n\n");
    out.push_str(
        "| controller | max tilt [rad] | tilt bound [rad] | inside the bound [s] | inside [%] \
         | time to goal [s] | peak torque [N m] | RMS torque [N m] | QP fallbacks |\n\
         |---|---|---|---|---|---|---|---|---|\n",
    );
    for e in entries {
        let m = e.metrics;
        let arrival = m.time_to_goal_s.map_or("not reached".to_string(), |t| format!("{t:.3}"));
        let _ = writeln!(
            out,
            "| {} | {:.4} | {} | {:.3} | {:.1} | {arrival} | {:.3} | {:.3} | {} |",
            e.controller,
            m.max_tilt_rad,
            m.tilt_bound_rad,
            m.time_inside_bound_s,
            100.0 * m.fraction_inside_bound,
            m.peak_torque_nm,
            m.rms_torque_nm,
            m.qp_fallbacks,
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim::metrics::Criteria;

    #[test]
    fn significant_keeps_four_digits_in_either_notation() {
        assert_eq!(significant(220.43), "220.4");
        assert_eq!(significant(0.05), "0.05000");
        assert_eq!(significant(1460.2), "1460");
        assert_eq!(significant(4.4e-9), "4.400e-9");
        assert_eq!(significant(-0.1138), "-0.1138");
        assert_eq!(significant(123456.0), "1.235e5");
    }

    #[test]
    fn rows_follow_the_papers_order_and_csv_round_trips() {
        let mut a = RunMetrics::default();
        let mut b = RunMetrics::default();
        for (i, name) in OUTPUTS.iter().enumerate() {
            let v = 0.1 + i as f64 / 3.0;
            a.metrics
                .insert(name.to_string(), Criteria { ise: v, itse: 2.0 * v, iae: 3.0, itae: 4.0 });
            b.metrics.insert(name.to_string(), Criteria { ise: -v, ..Criteria::default() });
        }
        let entries =
            [Entry { controller: "A", metrics: &a }, Entry { controller: "B", metrics: &b }];
        let order: Vec<(&str, &str)> = rows(&entries).map(|(o, c, _)| (o, c)).collect();
        assert_eq!(order[0], ("x", "A"));
        assert_eq!(order[1], ("x", "B"));
        assert_eq!(order[9], ("phi_z", "B"));
        let text = csv(&entries);
        let line = text.lines().nth(5).expect("phi_x, A");
        let fields: Vec<&str> = line.split(',').collect();
        assert_eq!(fields[..2], ["phi_x", "A"]);
        assert_eq!(fields[2].parse::<f64>().ok(), Some(a.metrics["phi_x"].ise));
        assert_eq!(fields[3].parse::<f64>().ok(), Some(a.metrics["phi_x"].itse));
    }
}
