//! Master trajectories: what the operator's hand does, as `q_m(t), q'_m(t), q''_m(t)`.
//!
//! [`SineTrajectory`] is the paper's command `q_m = 0.5 sin t` (Section IV) with its
//! derivatives in closed form. [`TableTrajectory`] replays a recorded motion from a CSV
//! table `t, q_1, ..., q_N`; its derivatives come from an interpolating cubic spline (see
//! there). Both are sampled at any `t` without allocating.
//!
//! ```
//! use plant_sim::{MasterTrajectory, SineTrajectory};
//! let paper = SineTrajectory::paper();
//! let m = paper.sample(core::f64::consts::FRAC_PI_2);
//! assert!((m.q[0] - 0.5).abs() < 1e-12 && m.qd[1].abs() < 1e-12 && (m.qdd[0] + 0.5).abs() < 1e-12);
//! ```

use rt_core::{MasterSample, Vector};

use crate::PlantError;

/// A master motion that can be sampled at any time.
pub trait MasterTrajectory<const N: usize> {
    /// Position, velocity and acceleration of the master at `t_s`.
    fn sample(&self, t_s: f64) -> MasterSample<N>;
}

/// `q_m(t) = offset + amplitude sin(omega t)` per joint, with exact derivatives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SineTrajectory<const N: usize> {
    /// Position at t = 0, rad.
    pub offset_rad: Vector<N>,
    /// Amplitude per joint, rad.
    pub amplitude_rad: Vector<N>,
    /// Angular frequency, rad/s.
    pub omega_rad_s: f64,
}

/// The amplitude of the paper's command of Section IV on every joint, rad.
pub const PAPER_AMPLITUDE_RAD: f64 = 0.5;

/// The angular frequency of the paper's command of Section IV, rad/s.
pub const PAPER_OMEGA_RAD_S: f64 = 1.0;

impl SineTrajectory<2> {
    /// The paper's command of Section IV: `q_m = [0.5 sin t, 0.5 sin t]`.
    pub fn paper() -> Self {
        Self {
            offset_rad: Vector::<2>::zeros(),
            amplitude_rad: Vector::<2>::repeat(PAPER_AMPLITUDE_RAD),
            omega_rad_s: PAPER_OMEGA_RAD_S,
        }
    }
}

impl<const N: usize> MasterTrajectory<N> for SineTrajectory<N> {
    fn sample(&self, t_s: f64) -> MasterSample<N> {
        let w = self.omega_rad_s;
        let (s, c) = (w * t_s).sin_cos();
        MasterSample {
            q: self.offset_rad + self.amplitude_rad * s,
            qd: self.amplitude_rad * (w * c),
            qdd: self.amplitude_rad * (-w * w * s),
        }
    }
}

/// A recorded master motion `t, q_1..q_N`, interpolated by a cubic spline.
///
/// **Derivatives.** The positions are interpolated with a cubic spline through every
/// sample (`C^2`, on a uniform or non-uniform time grid) with not-a-knot end conditions;
/// `q'` and `q''` are the spline's own derivatives. For a smooth motion sampled every
/// `h` seconds the errors are `O(h^4)` in `q`, `O(h^3)` in `q'` and `O(h^2)` in `q''`,
/// and unlike finite differences of the samples the derivatives are continuous between
/// samples, which matters because the controller feeds `q''_m` straight into the torque
/// (eq. 9). Noisy recordings should be filtered before they are tabulated: a spline
/// interpolates noise faithfully, and `q''` amplifies it by `1/h^2`.
///
/// **Outside the table** the master is at rest: before the first time at the first
/// position, from the last time on at the last position (zero velocity and
/// acceleration). The first time itself is inside: it gets the spline's derivatives.
///
/// ```
/// use plant_sim::{MasterTrajectory, TableTrajectory};
/// let csv = "t,q1\n0,0\n1,1\n2,4\n3,9\n"; // q = t^2: the spline is exact for it
/// let table = TableTrajectory::<1>::from_csv(csv).expect("valid table");
/// let m = table.sample(1.5);
/// assert!((m.q[0] - 2.25).abs() < 1e-12 && (m.qd[0] - 3.0).abs() < 1e-12 && (m.qdd[0] - 2.0).abs() < 1e-12);
/// assert_eq!(table.sample(10.0).q[0], 9.0);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct TableTrajectory<const N: usize> {
    t_s: Vec<f64>,
    q: Vec<Vector<N>>,
    /// The spline's second derivative at each knot.
    qdd: Vec<Vector<N>>,
}

/// The fewest samples a table may have (a not-a-knot spline needs four).
pub const MIN_TABLE_SAMPLES: usize = 4;

impl<const N: usize> TableTrajectory<N> {
    /// Parses a CSV table: one row per sample, `t` (s) then `N` positions (rad),
    /// separated by commas. Blank lines and lines starting with `#` are skipped; a first
    /// row whose first field is not a number is taken as the header. Times must be finite
    /// and strictly increasing; at least [`MIN_TABLE_SAMPLES`] rows.
    ///
    /// ```
    /// use plant_sim::TableTrajectory;
    /// let err = TableTrajectory::<2>::from_csv("t,q1,q2\n0,0,0\n1,0\n").unwrap_err();
    /// assert!(err.to_string().contains("line 3"));
    /// ```
    pub fn from_csv(text: &str) -> Result<Self, PlantError> {
        let mut t_s = Vec::new();
        let mut q = Vec::new();
        let mut seen_row = false;
        for (index, raw) in text.lines().enumerate() {
            let line = index + 1;
            let row = raw.trim();
            if row.is_empty() || row.starts_with('#') {
                continue;
            }
            let first_row = !seen_row;
            seen_row = true;
            let mut fields = row.split(',').map(str::trim);
            let first = fields.next().unwrap_or("");
            let Ok(t) = first.parse::<f64>() else {
                if first_row {
                    continue; // the header
                }
                return Err(table_error(line, format!("time `{first}` is not a number")));
            };
            let mut position = Vector::<N>::zeros();
            let mut count = 0;
            for field in fields {
                if count < N {
                    position[count] = field.parse::<f64>().map_err(|_| {
                        table_error(line, format!("q_{} = `{field}` is not a number", count + 1))
                    })?;
                }
                count += 1;
            }
            if count != N {
                return Err(table_error(
                    line,
                    format!(
                        "{} columns, expected {} (t and q_1..q_{N})",
                        count + 1,
                        N + 1
                    ),
                ));
            }
            if !t.is_finite() || position.iter().any(|x| !x.is_finite()) {
                return Err(table_error(line, "values must be finite".to_string()));
            }
            if let Some(&prev) = t_s.last()
                && t <= prev
            {
                return Err(table_error(
                    line,
                    format!("t = {t} does not increase (previous row has t = {prev})"),
                ));
            }
            t_s.push(t);
            q.push(position);
        }
        Self::from_samples(t_s, q)
    }

    /// A table from samples already in memory (`t_s` strictly increasing, finite).
    pub fn from_samples(t_s: Vec<f64>, q: Vec<Vector<N>>) -> Result<Self, PlantError> {
        if t_s.len() != q.len() {
            return Err(table_error(
                0,
                format!("{} times but {} positions", t_s.len(), q.len()),
            ));
        }
        if t_s.len() < MIN_TABLE_SAMPLES {
            return Err(table_error(
                0,
                format!(
                    "{} samples: at least {MIN_TABLE_SAMPLES} are needed",
                    t_s.len()
                ),
            ));
        }
        if let Some(i) = (1..t_s.len()).find(|&i| !t_s[i].is_finite() || t_s[i] <= t_s[i - 1]) {
            return Err(table_error(
                0,
                format!("sample {i}: t = {} does not increase", t_s[i]),
            ));
        }
        let qdd = spline_second_derivatives(&t_s, &q);
        Ok(Self { t_s, q, qdd })
    }

    /// Time of the first and the last sample, s.
    pub fn time_span_s(&self) -> (f64, f64) {
        (self.t_s[0], self.t_s[self.t_s.len() - 1])
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// Always false: a table has at least [`MIN_TABLE_SAMPLES`] samples.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }
}

impl<const N: usize> MasterTrajectory<N> for TableTrajectory<N> {
    fn sample(&self, t_s: f64) -> MasterSample<N> {
        let last = self.t_s.len() - 1;
        if t_s.is_nan() || t_s < self.t_s[0] {
            return MasterSample::at_rest(self.q[0]);
        }
        if t_s >= self.t_s[last] {
            return MasterSample::at_rest(self.q[last]);
        }
        // Interval i with t_i <= t < t_{i+1}.
        let i = self.t_s.partition_point(|&ti| ti <= t_s) - 1;
        let h = self.t_s[i + 1] - self.t_s[i];
        let a = (self.t_s[i + 1] - t_s) / h;
        let b = 1.0 - a;
        let (y0, y1) = (self.q[i], self.q[i + 1]);
        let (m0, m1) = (self.qdd[i], self.qdd[i + 1]);
        MasterSample {
            q: y0 * a + y1 * b + (m0 * (a * a * a - a) + m1 * (b * b * b - b)) * (h * h / 6.0),
            qd: (y1 - y0) / h + (m1 * (3.0 * b * b - 1.0) - m0 * (3.0 * a * a - 1.0)) * (h / 6.0),
            qdd: m0 * a + m1 * b,
        }
    }
}

/// The knot second derivatives `M_i` of the not-a-knot cubic spline through `(t, y)`.
///
/// Interior rows: `h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1} = r_i` with
/// `r_i = 6 ((y_{i+1} - y_i) / h_i - (y_i - y_{i-1}) / h_{i-1})`. Not-a-knot makes the
/// third derivative continuous at the second and the second-to-last knot:
/// `M_0 = (1 + h_0/h_1) M_1 - (h_0/h_1) M_2` (and its mirror at the end), which, substituted
/// into the first and last interior rows, keeps the system tridiagonal and diagonally
/// dominant; the Thomas algorithm solves it.
fn spline_second_derivatives<const N: usize>(t: &[f64], y: &[Vector<N>]) -> Vec<Vector<N>> {
    let n = t.len() - 1; // last knot index, >= 3
    let h: Vec<f64> = (0..n).map(|i| t[i + 1] - t[i]).collect();
    // Unknowns M_1..M_{n-1}; row j is knot j + 1.
    let rows = n - 1;
    let mut sub = vec![0.0; rows];
    let mut diag = vec![0.0; rows];
    let mut sup = vec![0.0; rows];
    let mut rhs = vec![Vector::<N>::zeros(); rows];
    for j in 0..rows {
        let i = j + 1;
        sub[j] = h[i - 1];
        diag[j] = 2.0 * (h[i - 1] + h[i]);
        sup[j] = h[i];
        rhs[j] = ((y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1]) * 6.0;
    }
    let (h0, h1) = (h[0], h[1]);
    diag[0] += h0 + h0 * h0 / h1;
    sup[0] -= h0 * h0 / h1;
    let (ha, hb) = (h[n - 2], h[n - 1]);
    diag[rows - 1] += hb + hb * hb / ha;
    sub[rows - 1] -= hb * hb / ha;
    // With 4 knots there are two unknowns and both end corrections hit the same rows;
    // the algebra above still holds row by row.
    for j in 1..rows {
        let w = sub[j] / diag[j - 1];
        diag[j] -= w * sup[j - 1];
        let prev = rhs[j - 1];
        rhs[j] -= prev * w;
    }
    let mut m = vec![Vector::<N>::zeros(); n + 1];
    m[rows] = rhs[rows - 1] / diag[rows - 1];
    for j in (0..rows - 1).rev() {
        m[j + 1] = (rhs[j] - m[j + 2] * sup[j]) / diag[j];
    }
    m[0] = m[1] * (1.0 + h0 / h1) - m[2] * (h0 / h1);
    m[n] = m[n - 1] * (1.0 + hb / ha) - m[n - 2] * (hb / ha);
    m
}

fn table_error(line: usize, reason: String) -> PlantError {
    PlantError::Trajectory { line, reason }
}

/// The trajectories a scenario can name.
#[derive(Clone, Debug, PartialEq)]
pub enum Trajectory<const N: usize> {
    /// Closed-form sinusoid.
    Sine(SineTrajectory<N>),
    /// Recorded table.
    Table(TableTrajectory<N>),
}

impl<const N: usize> MasterTrajectory<N> for Trajectory<N> {
    fn sample(&self, t_s: f64) -> MasterSample<N> {
        match self {
            Self::Sine(s) => s.sample(t_s),
            Self::Table(t) => t.sample(t_s),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spline_reproduces_a_cubic_on_a_non_uniform_grid() {
        // Not-a-knot splines are exact for cubics.
        let f = |t: f64| 0.3 * t * t * t - t * t + 2.0;
        let t = vec![0.0, 0.3, 1.0, 1.2, 2.0, 2.9];
        let q = t.iter().map(|&t| Vector::<1>::new(f(t))).collect();
        let table = TableTrajectory::<1>::from_samples(t, q).expect("valid");
        for k in 0..50 {
            let t = 0.01 + k as f64 * 0.057;
            let m = table.sample(t);
            assert!((m.q[0] - f(t)).abs() < 1e-12, "q at {t}");
            assert!(
                (m.qd[0] - (0.9 * t * t - 2.0 * t)).abs() < 1e-11,
                "qd at {t}"
            );
            assert!((m.qdd[0] - (1.8 * t - 2.0)).abs() < 1e-10, "qdd at {t}");
        }
    }

    #[test]
    fn header_comments_and_errors() {
        let ok = "# recorded\ntime,q1,q2\n0,0,0\n0.1,0.1,0\n\n0.2,0.2,0\n0.3,0.3,0\n";
        assert_eq!(TableTrajectory::<2>::from_csv(ok).expect("valid").len(), 4);
        let error = |csv: &str| TableTrajectory::<1>::from_csv(csv).unwrap_err().to_string();
        let err = error("0,0\n1,1\n1,2\n3,3\n");
        assert!(
            err.contains("line 3") && err.contains("does not increase"),
            "{err}"
        );
        assert!(error("0,0\n1,1\n2,2\n").contains("at least 4"));
        assert!(error("0,0\n1,x\n").contains("q_1 = `x`"));
    }
}
