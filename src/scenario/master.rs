//! `[master.trajectory]`: the master's motion, a sine or a recorded CSV.

use std::path::{Path, PathBuf};

use plant_sim::{SineTrajectory, TableTrajectory, Trajectory};
use rt_core::Vector;

use super::check::{Labels, check, check_vector, invalid};
use super::schema::TrajectoryFile;
use super::{ScenarioError, ranges};

impl TrajectoryFile {
    /// The motion; a sine starts at `q_m` (default 0), a CSV must start there if given.
    pub(super) fn check<const N: usize>(
        &self,
        labels: &Labels,
        q_m: Option<Vector<N>>,
        base_dir: Option<&Path>,
    ) -> Result<Trajectory<N>, ScenarioError> {
        match self {
            Self::Sine {
                amplitude_rad,
                omega_rad_s,
            } => Ok(Trajectory::Sine(SineTrajectory {
                offset_rad: q_m.unwrap_or_else(Vector::zeros),
                amplitude_rad: check_vector(
                    labels,
                    "master.trajectory.amplitude_rad",
                    amplitude_rad,
                    ranges::MASTER_AMPLITUDE,
                )?,
                omega_rad_s: check(
                    labels,
                    "master.trajectory.omega_rad_s",
                    *omega_rad_s,
                    ranges::MASTER_OMEGA,
                )?,
            })),
            Self::Csv { file } => {
                let field = "master.trajectory.file";
                let path = match base_dir {
                    Some(dir) if Path::new(file).is_relative() => dir.join(file),
                    _ => PathBuf::from(file),
                };
                let text = std::fs::read_to_string(&path)
                    .map_err(|e| invalid(field, format!("cannot read {}: {e}", path.display())))?;
                let table = TableTrajectory::<N>::from_csv(&text)
                    .map_err(|e| invalid(field, format!("{}: {e}", path.display())))?;
                let first = plant_sim::MasterTrajectory::sample(&table, table.time_span_s().0).q;
                if let Some(q_m) = q_m
                    && (q_m - first).amax() > 1e-9
                {
                    return Err(invalid(
                        "initial.q_m_rad",
                        format!(
                            "{} differs from the first row of {} ({}): remove it or make them equal",
                            list(&q_m),
                            path.display(),
                            list(&first),
                        ),
                    ));
                }
                Ok(Trajectory::Table(table))
            }
        }
    }
}

/// `[a, b, ...]`: a vector as the file writes it.
fn list<const N: usize>(v: &Vector<N>) -> String {
    let items: Vec<String> = v.iter().map(f64::to_string).collect();
    format!("[{}]", items.join(", "))
}
