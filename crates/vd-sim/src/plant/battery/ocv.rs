//! The open-circuit voltage of a cell as a function of its state of charge: a piecewise-linear
//! table (SoC, V), clamped outside its range.

use crate::error::Result;

/// Piecewise-linear open-circuit-voltage table, clamped outside its range.
#[derive(Debug, Clone, PartialEq)]
pub struct OcvTable {
    pub(super) points: Vec<[f64; 2]>,
}

impl OcvTable {
    /// Builds a table from `[SoC, V]` points that are strictly increasing in both coordinates.
    pub fn new(points: &[[f64; 2]]) -> Result<Self> {
        crate::plant::config::validate_ocv_table("ocv_table", points)?;
        Ok(Self {
            points: points.to_vec(),
        })
    }

    /// The `[SoC, V]` points.
    pub fn points(&self) -> &[[f64; 2]] {
        &self.points
    }

    /// OCV per cell (V) at state of charge `soc` (dimensionless), clamped to the table's end
    /// values.
    pub fn voltage(&self, soc: f64) -> f64 {
        self.voltage_near(soc, usize::MAX).0
    }

    /// [`OcvTable::voltage`], trying the segment `[points[hint], points[hint + 1]]` first (the one
    /// of the previous call: SoC moves slowly); also returns the segment used (`usize::MAX` if
    /// clamped). The same value as the plain search: the segment is the first whose upper end is
    /// `≥ soc`, which is unique because the table increases strictly.
    pub(crate) fn voltage_near(&self, soc: f64, hint: usize) -> (f64, usize) {
        let (first, last) = match (self.points.first(), self.points.last()) {
            (Some(f), Some(l)) => (*f, *l),
            _ => return (0.0, usize::MAX),
        };
        let interpolate = |a: &[f64; 2], b: &[f64; 2]| {
            let t = (soc - a[0]) / (b[0] - a[0]);
            a[1] + t * (b[1] - a[1])
        };
        if let (Some(a), Some(b)) = (self.points.get(hint), self.points.get(hint.wrapping_add(1)))
            && a[0] < soc
            && soc <= b[0]
            && soc < last[0]
        {
            return (interpolate(a, b), hint);
        }
        if soc.is_nan() || soc <= first[0] {
            return (first[1], usize::MAX);
        }
        if soc >= last[0] {
            return (last[1], usize::MAX);
        }
        for (i, w) in self.points.windows(2).enumerate() {
            if let [a, b] = w
                && soc <= b[0]
            {
                return (interpolate(a, b), i);
            }
        }
        (last[1], usize::MAX)
    }

    /// Highest OCV of the table (V), at the highest SoC.
    pub fn max_voltage(&self) -> f64 {
        self.points.last().map(|p| p[1]).unwrap_or(0.0)
    }
}
