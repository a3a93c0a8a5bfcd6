//! The whole file: every section checked, then the cross-section checks (the sampled
//! loop's stability, the delay line's size), assembled into a [`Scenario`].

use std::path::Path;

use rt_core::{DelayModel, JointState, MasterSample, Vector};

use super::check::{Labels, check, check_vector};
use super::schema::{DelayModelKind, InitialFile, ScenarioFile};
use super::{
    ControllerSettings, JOINTS, MAX_DELAY_LINE_SAMPLES, Overrides, RunSettings, Scenario,
    ScenarioError, defaults, ranges,
};

impl ScenarioFile {
    /// Checks every section; `default_name` when the file has no `name`.
    pub(super) fn check(
        self,
        default_name: String,
        base_dir: Option<&Path>,
        labels: &Labels,
        overrides: &Overrides,
    ) -> Result<Scenario, ScenarioError> {
        let mut warnings = Vec::new();
        let run = self.run.check(labels, &mut warnings)?;
        let controller = self.controller.check(labels)?;
        warn_unstable_lambda(&run, &controller, &mut warnings);
        let (delay, mut delay_label) = self.delay.check(labels)?;
        let delay_model = match self.delay.model() {
            DelayModelKind::Paper => DelayModel::Paper,
            DelayModelKind::Arrival => {
                delay_label.push_str(",arrival");
                DelayModel::Arrival
            }
        };
        let delay_change_settle_s = self
            .metrics
            .delay_change_settle_s
            .map(|v| {
                check(
                    labels,
                    "metrics.delay_change_settle_s",
                    v,
                    ranges::DELAY_CHANGE_SETTLE_S,
                )
            })
            .transpose()?;
        let (initial, q_m) = self.initial.check(labels)?;
        let master = self.master.trajectory.check(labels, q_m, base_dir)?;
        let master_rest =
            MasterSample::at_rest(plant_sim::MasterTrajectory::sample(&master, 0.0).q);
        let arm_nominal = self
            .arm
            .nominal
            .check(labels, "arm.nominal", &defaults::ARM_NOMINAL)?;
        let arm_true = self.arm.true_arm.check(labels, "arm.true", &arm_nominal)?;
        let safety = self.safety.check(labels, run.rate_hz, overrides)?;
        check_delay_line(
            labels,
            &run,
            delay.max_delay_ns(),
            safety.master_lookahead_periods(),
        )?;
        Ok(Scenario {
            name: self.name.unwrap_or(default_name),
            description: self.description.unwrap_or_default(),
            run,
            controller,
            delay,
            delay_label,
            delay_model,
            delay_change_settle_s,
            master,
            master_rest,
            initial,
            arm_nominal,
            arm_true,
            disturbance: super::disturbance::check_all(labels, &self.disturbance)?,
            limits: self.limits.check(labels)?,
            safety,
            faults: self.faults.as_ref().map(|f| f.check(labels)).transpose()?,
            warnings,
        })
    }
}

/// `Lambda h >= 2` is allowed but makes the sampled loop unstable: warn.
fn warn_unstable_lambda(
    run: &RunSettings,
    controller: &ControllerSettings,
    warnings: &mut Vec<String>,
) {
    let h = run.period_ns as f64 / 1e9;
    for (i, l) in controller.gains.lambda.iter().enumerate() {
        if l * h >= 2.0 {
            warnings.push(format!(
                "controller.lambda[{i}] * h = {l} * {h} s = {:.3} >= 2: the sampled loop is unstable (raise run.rate_hz above {:.0} Hz)",
                l * h,
                l / 2.0
            ));
        }
    }
}

/// The delay line the largest delay needs at this rate must fit.
fn check_delay_line(
    labels: &Labels,
    run: &RunSettings,
    max_delay_ns: i64,
    lookahead_periods: u32,
) -> Result<(), ScenarioError> {
    let required =
        rt_core::pipeline::required_line_capacity(max_delay_ns, run.period_ns, lookahead_periods);
    if required > MAX_DELAY_LINE_SAMPLES {
        return Err(ScenarioError::Invalid {
            field: labels.name("delay"),
            reason: format!(
                "a maximum delay of {} s at {} Hz needs a delay line of {required} samples: allowed is at most {MAX_DELAY_LINE_SAMPLES} (lower the delay or the rate)",
                max_delay_ns as f64 / 1e9,
                run.rate_hz
            ),
        });
    }
    Ok(())
}

impl InitialFile {
    /// The slave's initial state, and the master's rest position if the file gives one.
    fn check(
        &self,
        labels: &Labels,
    ) -> Result<(JointState<JOINTS>, Option<Vector<JOINTS>>), ScenarioError> {
        let zero = Vector::repeat(defaults::INITIAL);
        let q = match &self.q_s_rad {
            Some(v) => check_vector(labels, "initial.q_s_rad", v, ranges::INITIAL_Q)?,
            None => zero,
        };
        let qd = match &self.qd_s_rad_s {
            Some(v) => check_vector(labels, "initial.qd_s_rad_s", v, ranges::INITIAL_QD)?,
            None => zero,
        };
        let q_m = self
            .q_m_rad
            .as_ref()
            .map(|v| check_vector(labels, "initial.q_m_rad", v, ranges::INITIAL_Q))
            .transpose()?;
        Ok((JointState { q, qd }, q_m))
    }
}
