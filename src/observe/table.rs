//! The rows in which `vibrobox simulate`, `vibrobox analyze` and `vibrobox-view live` print
//! what was measured: one name, JSON key, value (± standard error) and unit per quantity,
//! defined once so that the three tables agree row for row.

use super::Measurements;

/// One row of a results table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    pub name: &'static str,
    /// The quantity's key in `--json` output.
    pub key: &'static str,
    pub value: f64,
    /// Its standard error (NaN: none).
    pub err: f64,
    pub unit: &'static str,
}

impl std::fmt::Display for Row {
    /// `  name  key  value ± err unit`, in fixed columns.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let value = if self.err.is_finite() {
            format!("{:>12.5e} ± {:.2e}", self.value, self.err)
        } else {
            format!("{:>12.5e}", self.value)
        };
        write!(
            f,
            "  {:<34} {:<18} {value} {}",
            self.name, self.key, self.unit
        )
    }
}

const fn row(
    name: &'static str,
    key: &'static str,
    value: f64,
    err: f64,
    unit: &'static str,
) -> Row {
    Row {
        name,
        key,
        value,
        err,
        unit,
    }
}

/// The wall quantities of a vibrated box: pressures, collision rates, impulse per lid hit.
pub fn wall_rows(m: &Measurements) -> [Row; 5] {
    [
        row(
            "pressure on lid",
            "pressure_lid",
            m.pressure_lid,
            m.pressure_lid_err,
            "N/m",
        ),
        row(
            "pressure on piston",
            "pressure_piston",
            m.pressure_piston,
            m.pressure_piston_err,
            "N/m",
        ),
        row(
            "lid collision rate C_up",
            "rate_lid",
            m.rate_lid,
            m.rate_lid_err,
            "1/s",
        ),
        row(
            "piston collision rate C_low",
            "rate_piston",
            m.rate_piston,
            m.rate_piston_err,
            "1/s",
        ),
        row(
            "mean impulse per lid hit",
            "mean_impulse_lid",
            m.mean_impulse_lid,
            f64::NAN,
            "kg·m/s",
        ),
    ]
}

/// The bulk pressure of a periodic box (collision virial).
pub fn virial_row(m: &Measurements) -> Row {
    row(
        "pressure (collision virial)",
        "pressure_virial",
        m.pressure_virial.unwrap_or(f64::NAN),
        f64::NAN,
        "N/m",
    )
}

/// The granular temperature.
pub fn temperature_row(m: &Measurements) -> Row {
    row(
        "granular temperature T",
        "temperature",
        m.temperature,
        m.temperature_err,
        "J",
    )
}

/// The energy injected by the piston and dissipated in collisions.
pub fn energy_rows(m: &Measurements) -> [Row; 2] {
    [
        row(
            "energy injected by piston",
            "energy_injected",
            m.energy_injected,
            f64::NAN,
            "J",
        ),
        row(
            "energy dissipated",
            "energy_dissipated",
            m.energy_dissipated,
            f64::NAN,
            "J",
        ),
    ]
}

/// The run's own checks: the energy balance residual and the largest overlap.
pub fn check_rows(m: &Measurements) -> [Row; 2] {
    [
        row(
            "energy balance residual",
            "energy_balance_error",
            m.energy_balance_error,
            f64::NAN,
            "J",
        ),
        row(
            "largest overlap",
            "max_overlap",
            m.max_overlap,
            f64::NAN,
            "m",
        ),
    ]
}

/// What a run measured: the wall rows (vibrated) or the virial pressure (periodic), the
/// temperature and the energies.
pub fn measured_rows(m: &Measurements, vibrated: bool) -> Vec<Row> {
    let mut rows = if vibrated {
        wall_rows(m).to_vec()
    } else {
        vec![virial_row(m)]
    };
    rows.push(temperature_row(m));
    rows.extend(energy_rows(m));
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fixed columns the tables have always had: name in 34, key in 18, value in 12 with
    /// its error to 3 significant digits.
    #[test]
    fn rows_print_in_fixed_columns() {
        let r = row("pressure on lid", "pressure_lid", 0.3307, 0.0021, "N/m");
        assert_eq!(
            r.to_string(),
            "  pressure on lid                    pressure_lid         3.30700e-1 ± 2.10e-3 N/m"
        );
        let r = row("largest overlap", "max_overlap", 1e-13, f64::NAN, "m");
        assert_eq!(
            r.to_string(),
            "  largest overlap                    max_overlap         1.00000e-13 m"
        );
    }
}
