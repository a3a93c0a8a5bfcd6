//! `[[disturbance]]`: zero or more terms, summed.

use plant_sim::{DisturbanceSum, DisturbanceTerm, Friction, MAX_DISTURBANCE_TERMS, Sinusoid};
use rt_core::Vector;

use super::check::{Labels, check, check_vector, check_vector_or, invalid, too_many};
use super::schema::DisturbanceFile;
use super::{ScenarioError, defaults, ranges};

/// Every term checked (at most [`MAX_DISTURBANCE_TERMS`]), summed.
pub(super) fn check_all<const N: usize>(
    labels: &Labels,
    terms: &[DisturbanceFile],
) -> Result<DisturbanceSum<N>, ScenarioError> {
    if terms.len() > MAX_DISTURBANCE_TERMS {
        return Err(too_many(
            "disturbance",
            "terms",
            terms.len(),
            MAX_DISTURBANCE_TERMS,
        ));
    }
    let terms = terms
        .iter()
        .enumerate()
        .map(|(i, d)| d.check(labels, &format!("disturbance[{i}]")))
        .collect::<Result<Vec<_>, _>>()?;
    DisturbanceSum::from_terms(terms).map_err(|e| invalid("disturbance", e.to_string()))
}

impl DisturbanceFile {
    fn check<const N: usize>(
        &self,
        labels: &Labels,
        path: &str,
    ) -> Result<DisturbanceTerm<N>, ScenarioError> {
        let at = |name: &str| format!("{path}.{name}");
        match self {
            Self::PaperEq46 => Ok(DisturbanceTerm::PaperEq46),
            Self::Sinusoid {
                amplitude_nm,
                frequency_hz,
                phase_rad,
            } => Ok(DisturbanceTerm::Sinusoid(Sinusoid {
                amplitude_nm: check_vector(
                    labels,
                    &at("amplitude_nm"),
                    amplitude_nm,
                    ranges::SINUSOID_AMPLITUDE,
                )?,
                frequency_hz: check(
                    labels,
                    &at("frequency_hz"),
                    *frequency_hz,
                    ranges::SINUSOID_FREQUENCY,
                )?,
                phase_rad: check(labels, &at("phase_rad"), *phase_rad, ranges::SINUSOID_PHASE)?,
            })),
            Self::Friction {
                viscous_nm_s_per_rad,
                coulomb_nm,
                velocity_scale_rad_s,
            } => {
                let none = Vector::repeat(defaults::FRICTION_COEFFICIENT);
                Ok(DisturbanceTerm::Friction(Friction {
                    viscous_nm_s_per_rad: check_vector_or(
                        labels,
                        &at("viscous_nm_s_per_rad"),
                        viscous_nm_s_per_rad.as_deref(),
                        ranges::FRICTION_VISCOUS,
                        none,
                    )?,
                    coulomb_nm: check_vector_or(
                        labels,
                        &at("coulomb_nm"),
                        coulomb_nm.as_deref(),
                        ranges::FRICTION_COULOMB,
                        none,
                    )?,
                    velocity_scale_rad_s: check(
                        labels,
                        &at("velocity_scale_rad_s"),
                        *velocity_scale_rad_s,
                        ranges::FRICTION_VELOCITY_SCALE,
                    )?,
                }))
            }
        }
    }
}
