//! What a scenario builds: the tracking controller and the safety pipeline's
//! configuration, the same for `teleop sim`, the timing replay and the controller
//! process; and the in-process pipeline that `teleop sim` and the timing replay both run
//! (their plant is [`super::build_world_plant`]'s).

use rt_core::pipeline::{PipelineConfig, SlavePipeline, TrackingController};
use rt_core::{RobustSmcDob, Smc, SmcDob};

use super::SimError;
use crate::scenario::{ArmDynamics, ControllerKind, Scenario};

/// The tracking controller of the scenario.
pub fn build_controller<const N: usize, D: ArmDynamics<N>>(
    sc: &Scenario<N, D>,
) -> Result<TrackingController<D, N>, SimError> {
    let c = &sc.controller;
    let dt_s = crate::ticks::period_s(sc.run.period_ns);
    let setup = |e: rt_core::CoreError| SimError::Setup(format!("controller: {e}"));
    // A per-joint switching gain, if the scenario gives one (else the scalar law).
    macro_rules! per_joint {
        ($law:expr) => {
            match c.switching_gains {
                Some(g) => $law.with_switching_gains(g).map_err(setup)?,
                None => $law,
            }
        };
    }
    match (c.kind, c.observer_x) {
        (ControllerKind::Smc, _) => Ok(TrackingController::Smc(per_joint!(
            Smc::new(sc.arm.nominal, c.gains, c.torque_limit).map_err(setup)?
        ))),
        (ControllerKind::SmcDob, Some(x)) => Ok(TrackingController::SmcDob(per_joint!(
            SmcDob::new(sc.arm.nominal, c.gains, x, dt_s, c.torque_limit).map_err(setup)?
        ))),
        (ControllerKind::RobustSmcDob, Some(x)) => {
            let (Some(k), Some(shaping)) = (c.reaching_gain, c.shaping) else {
                return Err(SimError::Setup(
                    "controller.reaching_gain: required with kind = \"robust-smc-dob\"".into(),
                ));
            };
            Ok(TrackingController::RobustSmcDob(per_joint!(
                RobustSmcDob::new(sc.arm.nominal, c.gains, k, x, shaping, dt_s, c.torque_limit)
                    .map_err(setup)?
            )))
        }
        (ControllerKind::SmcDob | ControllerKind::RobustSmcDob, None) => {
            Err(SimError::Setup(format!(
                "controller.observer: required with kind = \"{}\"",
                c.kind.as_str()
            )))
        }
    }
}

/// The pipeline configuration of the scenario, for a run whose tick 0 is at `start_ns`:
/// what `teleop sim` and the controller process both build.
pub fn pipeline_config<const N: usize, D>(sc: &Scenario<N, D>, start_ns: i64) -> PipelineConfig<N> {
    let s = &sc.safety;
    PipelineConfig {
        period_ns: sc.run.period_ns,
        start_ns,
        delay: sc.delay.profile.clone(),
        delay_model: sc.delay.model,
        master_rest: sc.master_rest,
        limits: sc.limits,
        future_tolerance_ns: s.future_tolerance_ns,
        master_watchdog: s.master_watchdog,
        max_missed_state_periods: s.plant_missed_periods,
        safe_stop: s.safe_stop,
        master_lookahead_periods: s.master_lookahead_periods(),
        following_error: s.following_error,
    }
}

/// The delay line (samples) of the controller process's pipeline, and of a replay of its
/// recording: `max_delay * rate + 5` must fit. 16384 holds 16 s at 1 kHz, 4 s at 4 kHz.
pub const LINK_CAPACITY: usize = 16_384;

/// The scenario's safety pipeline around its tracking controller, tick 0 at `start_ns`,
/// with a delay line of `CAP` samples.
pub fn build_pipeline<const CAP: usize, const N: usize, D: ArmDynamics<N>>(
    sc: &Scenario<N, D>,
    start_ns: i64,
) -> Result<SlavePipeline<TrackingController<D, N>, D, N, CAP>, SimError> {
    SlavePipeline::new(
        pipeline_config(sc, start_ns),
        build_controller(sc)?,
        sc.arm.nominal,
    )
    .map_err(|e| SimError::Setup(format!("pipeline: {e}")))
}
